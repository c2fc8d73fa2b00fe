"""Tiny, learnable contract-(2) shard directories for the BlazeGaze tests.

Each frame is a drawn eye patch (128x512 RGB): two eyes whose irises move with the gaze direction
relative to the head (so the model needs both the patch and the head pose), with per-subject skin
and iris colour and a per-subject "kappa" offset (what calibration must correct). Head poses come
in pose groups (a still head per group), as the synthetic engine writes them.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from webeyetrack.training.blazegaze.data import write_shard_dir

SCREEN_CM = np.array([34.0, 19.0], dtype=np.float32)


def _rot(yaw: float, pitch: float) -> np.ndarray:
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rx = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    return (ry @ rx).astype(np.float32)


def make_arrays(n_subjects: int = 6, groups: int = 3, per_group: int = 12, seed: int = 0, eye_features: int = 4):
    rng = np.random.default_rng(seed)
    cols: dict[str, list] = {k: [] for k in (
        "patch", "head_R", "face_origin_cm", "target_norm", "target_cm", "eye_features", "ear", "subject",
        "frame_id", "true_head_R", "true_face_origin_cm", "true_eye_to_target_cm", "pose_group")}
    fid = 0
    for s in range(n_subjects):
        skin = rng.uniform(120, 220, 3)
        iris = rng.uniform(20, 90, 3)
        kappa = rng.normal(0, 0.08, 2)
        for g in range(groups):
            yaw, pitch = rng.normal(0, 0.12), rng.normal(0, 0.08)
            origin = np.array([rng.normal(0, 4), rng.normal(8, 3), rng.uniform(45, 65)], dtype=np.float32)
            R = _rot(yaw, pitch)
            for _ in range(per_group):
                t = rng.uniform(-0.45, 0.45, 2).astype(np.float32)
                # iris offset ~ gaze direction relative to the head, plus the subject's kappa
                rel = t + kappa - np.array([yaw, pitch]) * 1.5 - (origin[:2] - [0, 8]) / 60
                img = np.empty((128, 512, 3), np.uint8)
                img[:] = skin.astype(np.uint8)
                for cx in (128, 384):
                    cv2.ellipse(img, (cx, 64), (90, 40), 0, 0, 360, (235, 235, 235), -1)
                    ix = int(cx + np.clip(rel[0], -1, 1) * 70)
                    iy = int(64 + np.clip(rel[1], -1, 1) * 30)
                    cv2.circle(img, (ix, iy), 22, tuple(float(c) for c in iris), -1)
                    cv2.circle(img, (ix, iy), 8, (10, 10, 10), -1)
                img = np.clip(img + rng.normal(0, 4, img.shape), 0, 255).astype(np.uint8)
                cols["patch"].append(img)
                cols["head_R"].append(R + rng.normal(0, 0.01, (3, 3)).astype(np.float32))
                cols["face_origin_cm"].append(origin + rng.normal(0, 0.3, 3).astype(np.float32))
                cols["target_norm"].append(t)
                cols["target_cm"].append((t + 0.5) * SCREEN_CM)
                cols["eye_features"].append(np.resize(np.concatenate([rel, rel * 0.5]), eye_features).astype(np.float32)
                                            + rng.normal(0, 0.02, eye_features).astype(np.float32))
                cols["ear"].append(np.array([0.3, 0.3], np.float32))
                cols["subject"].append(f"toy-v{s:03d}")
                cols["frame_id"].append(fid)
                cols["true_head_R"].append(R)
                cols["true_face_origin_cm"].append(origin)
                cols["true_eye_to_target_cm"].append(np.float32(origin[2] + 2))
                cols["pose_group"].append(g)
                fid += 1
    dtypes = {"frame_id": np.int64, "pose_group": np.int32, "true_eye_to_target_cm": np.float32}
    out = {}
    for k, v in cols.items():
        if k == "subject":
            out[k] = np.array(v, dtype="<U32")
        elif k == "patch":
            out[k] = np.stack(v).astype(np.uint8)
        else:
            out[k] = np.asarray(v, dtype=dtypes.get(k, np.float32))
    return out


def write_toy_shards(out_dir: Path, **kw) -> Path:
    shard_size = kw.pop("shard_size", 64)
    return write_shard_dir(out_dir, make_arrays(**kw), shard_size=shard_size,
                           generator={"name": "tests/blazegaze/toy_shards.py", "seed": kw.get("seed", 0)})
