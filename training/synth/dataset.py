"""``webeyetrack synth dataset``: training shards in the ``webeyetrack-shards/1`` format (contract 2).

Every sample is a render that went through exactly what inference does: MediaPipe
(:class:`webeyetrack.landmarks.FaceLandmarker`) on the rendered frame, then
:class:`webeyetrack.geometry.frame.FrameGeometry` (eye state, metric head pose, eye patch, eye
features) with the render's true intrinsics and one running face-scale estimate per subject.
Frames where MediaPipe finds no face, the pose cannot be measured or the eyes are closed are not
written; the manifest counts them.

Samples come in *pose groups*: one subject, one camera, one light and background and one still
head position (with sub-centimetre / 1-degree sway), looking at ``poses_per_group`` random
targets. A task renders whole groups and writes one shard, seeded by ``(seed, task)``, so the
output does not depend on the number of workers.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
from tqdm import tqdm

FORMAT = "webeyetrack-shards/1"
VERSION = "synth-2"  # 2: per-eye kappa + eyeball size; screens of 13-27 in, labels on the model screen
FIELDS = {
    "patch": "uint8 (n,128,512,3) RGB eye patch from FrameGeometry on MediaPipe's landmarks of the render",
    "head_R": "float32 (n,3,3) head->camera rotation ESTIMATED by the geometry core (what inference sees)",
    "face_origin_cm": "float32 (n,3) ESTIMATED face origin (midpoint of the eye centres), camera frame, cm",
    "target_norm": "float32 (n,2) true point of gaze normalised on the label screen (manifest generator.label_screen, "
                   "constants.MODEL_SCREEN_*), [-0.5,0.5]^2, +x right, +y down",
    "target_cm": "float32 (n,2) true point of gaze, cm from the label screen's top-left corner",
    "screen": "float32 (n,3) the screen the subject looked at in this frame: width_cm, height_cm, camera_offset_cm",
    "eye_features": "float32 (n,F) FrameGeometry eye features (webeyetrack.geometry.frame.EYE_FEATURE_NAMES)",
    "ear": "float32 (n,2) eye aspect ratios (right, left) from MediaPipe's landmarks",
    "subject": "<U32 (n,) subject id, identity x variation, e.g. astronaut-v007",
    "frame_id": "int64 (n,) unique render id within the dataset (task * 10^6 + index)",
    "true_head_R": "float32 (n,3,3) true head->camera rotation (same head frame as the estimator)",
    "true_face_origin_cm": "float32 (n,3) true midpoint of the eye-corner midpoints, camera frame, cm",
    "true_eye_to_target_cm": "float32 (n,) mean distance from the two true eyeball centres to the target, cm",
    "pose_group": "int32 (n,) id of the still head pose the sample was rendered around (unique in the dataset)",
}


def _config(seed: int, n_subjects: int, poses_per_group: int, head_pose_method: str) -> dict:
    from .scene import CameraRanges, PoseRanges, ScreenRanges, model_screen

    ls = model_screen()
    return {"seed": seed, "n_subjects": n_subjects, "poses_per_group": poses_per_group, "version": VERSION,
            # FrameGeometry's head-pose method: the model's R and face-origin inputs come from it
            "head_pose_method": head_pose_method,
            "poses": asdict(PoseRanges()), "cameras": asdict(CameraRanges()), "screens": asdict(ScreenRanges()),
            "label_screen": {"width_cm": ls.width_cm, "height_cm": ls.height_cm, "camera_offset_cm": ls.camera_offset_cm},
            "degradation": 1.0,
            "blink_prob": 0.05, "head_sway": {"cm": 0.3, "deg": 1.0}}


def _render_task(args: tuple) -> dict:
    """Render groups ``[g0, g1)`` and write ``out/shard-<task>.npz``. Runs in a worker."""
    task, g0, g1, out, seed, names, poses_per_group, head_pose_method = args
    import cv2

    cv2.setNumThreads(1)
    from webeyetrack.geometry.face_model import FaceModel
    from webeyetrack.geometry.frame import FrameGeometry
    from webeyetrack.landmarks import FaceLandmarker

    from .render import render
    from .scene import FrameSampler, ScreenRanges, head_pose_for, model_screen, sample_target
    from .scene import labels as make_labels
    from .webcam import Degradation, background, degrade, sample_lighting

    fm = FaceModel.load()
    sampler = FrameSampler(seed=seed, subjects=tuple(names))
    screens, label_screen = ScreenRanges(), model_screen()
    cols: dict[str, list] = {k: [] for k in FIELDS}
    skipped = {"no_face": 0, "too_small": 0, "eyes_closed": 0}
    geoms: dict[tuple, FrameGeometry] = {}
    subjects_seen = set()
    with FaceLandmarker(static_image_mode=True, max_num_faces=1) as fl:
        for g in range(g0, g1):
            rng = np.random.default_rng([seed, g])
            sampler.rng = rng
            name = names[g % len(names)]
            subj = sampler.subject(name)
            intr = sampler.intrinsics()
            p = sampler.poses
            yaw, pitch, roll = (float(rng.uniform(*r)) for r in (p.yaw, p.pitch, p.roll))
            dist = float(rng.uniform(*p.distance))
            half_w = 0.55 * dist * (intr.width / 2) / intr.fx
            half_h = 0.55 * dist * (intr.height / 2) / intr.fy
            pos = np.array([np.clip(rng.uniform(*p.x), -half_w, half_w), np.clip(rng.uniform(*p.y), -half_h, half_h), dist])
            bg = background(rng, intr.width, intr.height)
            light = sample_lighting(rng)
            screen = screens.sample(rng)
            key = (name, intr.width, intr.height, round(intr.fx, 3))
            geom = geoms.setdefault(key, FrameGeometry(intr, fm, head_pose_method=head_pose_method))
            for j in range(poses_per_group):
                d = rng.normal(0, 1.0, 3)
                R, t = head_pose_for(subj, yaw + d[0], pitch + d[1], roll + 0.5 * d[2], pos + rng.normal(0, 0.3, 3))
                # the target on this group's screen; the label is the same camera-plane point
                # normalised on the model's (bigger, virtual) screen
                tn_real = sample_target(rng, screen, subj, R, t)
                target_cam = screen.norm_to_camera(tn_real)
                tn = label_screen.camera_to_norm(target_cam)
                blink = float(rng.uniform(0.5, 1.0)) if rng.random() < 0.05 else 0.0
                res = render(subj, intr, R, t, target_cam, blink=blink,
                             pupil_scale=float(rng.uniform(0.8, 1.25)), lighting=light, background=bg)
                img = degrade(res.image, Degradation.sample(rng, 1.0), rng)
                det = fl.detect(img)
                feats = geom.process(det.landmarks_px if det.face_present else None, img, det.num_faces)
                if feats.status != "ok":
                    skipped[feats.status if feats.status in skipped else "no_face"] += 1
                    continue
                if feats.eye_state != "open":
                    skipped["eyes_closed"] += 1
                    continue
                lab = make_labels(res, subj, intr, label_screen, R, t, tn, "")
                cols["patch"].append(feats.eye_patch)
                cols["head_R"].append(feats.recon.R)
                cols["face_origin_cm"].append(feats.recon.face_origin_cm)
                cols["target_norm"].append(tn)
                cols["target_cm"].append(lab["target_cm"])
                cols["screen"].append((screen.width_cm, screen.height_cm, screen.camera_offset_cm))
                cols["eye_features"].append(feats.eye_features)
                cols["ear"].append(feats.ear)
                cols["subject"].append(name)
                cols["frame_id"].append(task * 1_000_000 + (g - g0) * poses_per_group + j)
                cols["true_head_R"].append(R)
                cols["true_face_origin_cm"].append(lab["face_origin_cm"])
                cols["true_eye_to_target_cm"].append(lab["eye_to_target_cm"])
                cols["pose_group"].append(g)
                subjects_seen.add(name)
    n = len(cols["patch"])
    f32 = np.float32
    arrays = {
        "patch": np.asarray(cols["patch"], np.uint8).reshape(n, 128, 512, 3),
        "head_R": np.asarray(cols["head_R"], f32).reshape(n, 3, 3),
        "face_origin_cm": np.asarray(cols["face_origin_cm"], f32).reshape(n, 3),
        "target_norm": np.asarray(cols["target_norm"], f32).reshape(n, 2),
        "target_cm": np.asarray(cols["target_cm"], f32).reshape(n, 2),
        "screen": np.asarray(cols["screen"], f32).reshape(n, 3),
        "eye_features": np.asarray(cols["eye_features"], f32).reshape(n, -1) if n else np.zeros((0, 0), f32),
        "ear": np.asarray(cols["ear"], f32).reshape(n, 2),
        "subject": np.asarray(cols["subject"], dtype="<U32"),
        "frame_id": np.asarray(cols["frame_id"], np.int64),
        "true_head_R": np.asarray(cols["true_head_R"], f32).reshape(n, 3, 3),
        "true_face_origin_cm": np.asarray(cols["true_face_origin_cm"], f32).reshape(n, 3),
        "true_eye_to_target_cm": np.asarray(cols["true_eye_to_target_cm"], f32).reshape(n),
        "pose_group": np.asarray(cols["pose_group"], np.int32),
    }
    fname = f"shard-{task:05d}.npz"
    np.savez_compressed(Path(out) / fname, **arrays)
    return {"file": fname, "num_samples": n, "attempted": (g1 - g0) * poses_per_group, "skipped": skipped,
            "subjects": sorted(subjects_seen)}


def write_dataset(out: Path, n: int, seed: int = 0, workers: int = 1, n_subjects: int = 60,
                  shard_size: int = 1000, poses_per_group: int = 10, progress: bool = True,
                  head_pose_method: str | None = None, identities: tuple[str, ...] | None = None,
                  first_variation: int = 0) -> dict:
    """Render ``n`` frames (rounded up to whole pose groups) into shards under ``out`` and write
    ``manifest.json``. Returns the manifest. ``head_pose_method`` is FrameGeometry's (default
    ``constants.HEAD_POSE_METHOD``); a model trained on the shards must be run with the same one,
    which is why the manifest and the model card record it. ``identities``: what the subjects cycle
    through (default: the two photos; see ``identity.parse_identities``); ``first_variation``: the
    subjects' first variation index (training sets use 0..; validation renders of unseen faces 120..)."""
    from webeyetrack import constants

    head_pose_method = head_pose_method or constants.HEAD_POSE_METHOD
    if head_pose_method not in constants.HEAD_POSE_METHODS:
        raise ValueError(f"head_pose_method must be one of {constants.HEAD_POSE_METHODS}, got {head_pose_method!r}")
    if n <= 0 or workers <= 0 or n_subjects <= 0 or shard_size <= 0 or poses_per_group <= 0:
        raise ValueError("n, workers, subjects, shard_size and poses_per_group must be positive")
    if first_variation < 0:
        raise ValueError("first_variation must be >= 0")
    from .identity import PHOTOS, subject_names

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = subject_names(n_subjects, tuple(identities) if identities else tuple(PHOTOS), first_variation)
    n_groups = -(-n // poses_per_group)
    # One task = one shard of at most shard_size frames; at least 4 tasks per worker so that
    # all workers stay busy and the progress bar moves.
    frames_per_task = max(poses_per_group, min(shard_size, -(-n // (4 * workers))))
    groups_per_task = max(1, frames_per_task // poses_per_group)
    tasks = [(i, g0, min(g0 + groups_per_task, n_groups), str(out), seed, names, poses_per_group, head_pose_method)
             for i, g0 in enumerate(range(0, n_groups, groups_per_task))]
    t0 = time.perf_counter()
    results = []
    bar = tqdm(total=n_groups * poses_per_group, desc="synth dataset", unit="frame", disable=not progress)
    if workers == 1:
        for tk in tasks:
            results.append(_render_task(tk))
            bar.update(results[-1]["attempted"])
    else:
        # spawn, not fork: MediaPipe/TensorFlow threads do not survive a fork.
        ctx = mp.get_context("spawn")
        with ctx.Pool(workers) as pool:
            for r in pool.imap_unordered(_render_task, tasks):
                results.append(r)
                bar.update(r["attempted"])
    bar.close()
    results.sort(key=lambda r: r["file"])
    skipped = {k: sum(r["skipped"][k] for r in results) for k in results[0]["skipped"]}
    manifest = {
        "format": FORMAT,
        "num_samples": int(sum(r["num_samples"] for r in results)),
        "patch_shape": [128, 512, 3],
        "shards": [{"file": r["file"], "num_samples": r["num_samples"]} for r in results],
        "subjects": sorted({s for r in results for s in r["subjects"]}),
        "fields": FIELDS,
        "skipped": skipped,
        "attempted": int(sum(r["attempted"] for r in results)),
        "generator": {**_config(seed, n_subjects, poses_per_group, head_pose_method), "workers": workers,
                      "identities": sorted({n.rsplit("-v", 1)[0] for n in names}),
                      "seconds": round(time.perf_counter() - t0, 2)},
    }
    (out / "manifest.json").write_text(json.dumps(manifest, indent=2))
    if progress:
        print(f"wrote {manifest['num_samples']} samples in {len(results)} shards to {out} "
              f"(skipped {skipped}) in {manifest['generator']['seconds']:.0f} s")
    return manifest
