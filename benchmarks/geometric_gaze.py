"""A calibrated geometric eye model on MediaPipe's iris landmarks, on calibration_correction.py's sessions.

Issue #13 asks for gaze that holds after the head moves, on faces the model has never seen. A
geometric model does not learn faces at all: each eye is a sphere whose centre is fixed in the head
frame (the eye corners' midpoint of the canonical face, plus an offset), the iris centre is where
the ray through MediaPipe's iris landmark (468 right, 473 left) meets that sphere, and the visual
axis is the centre-to-iris direction turned by a per-eye kappa (yaw, pitch in the head frame). The
point of gaze is the mean of the two eyes' rays on the screen plane. Eight numbers per person
(offset dx, dy, dz; radius; kappa yaw and pitch per eye) are fitted on the calibration dots' frames
by least squares with a weak prior, then the validation dots are scored as the session benchmark
scores them (accuracy of each dot's mean answer, cm).

    .venv/bin/python benchmarks/geometric_gaze.py [--sessions 12] [--start 0] [--painted] [--true-iris]

--true-iris replaces MediaPipe's iris centres by the renderer's own projections (truth.csv): what
the model would give with perfect iris landmarks and the tracker's estimated head pose.
Sessions must have been rendered by calibration_correction.py (build/bench/correction/).
"""

from __future__ import annotations

import argparse
import csv
import importlib.util
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares
from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
EYES = {"right": (33, 133, 468), "left": (362, 263, 473)}
#: prior (offset dx, dy, dz cm from the corners' midpoint, head frame: x subject's left, y down, z into
#: the head; eyeball radius cm; kappa yaw, pitch per eye, rad) and its standard deviation
P0 = np.array([0.0, 0.0, 1.0, 1.2, 0.0, 0.0, 0.0, 0.0])
PRIOR_SD = np.array([0.5, 0.5, 0.5, 0.15, 0.1, 0.1, 0.1, 0.1])


def _cc():
    spec = importlib.util.spec_from_file_location("calibration_correction", ROOT / "benchmarks" / "calibration_correction.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _turn(v, yaw, pitch):
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    rot = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]]) @ np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    return v @ rot.T


def predict(p, d, screen, verts, intr):
    """Normalised points of gaze (N, 2) of frames ``d`` (R, t, scale, iris px) for parameters ``p``;
    ``intr``: the camera's Intrinsics."""
    out = []
    for k, (name, (a, b, _iris)) in enumerate(EYES.items()):  # iris columns: d["iris"][:, k]
        side = 1.0 if name == "right" else -1.0
        centre_head = 0.5 * (verts[a] + verts[b]) + np.array([side * p[0], p[1], p[2]])
        centre = np.einsum("nij,j->ni", d["R"], centre_head) * d["scale"][:, None] + d["t"]
        ray = intr.rays(d["iris"][:, k])
        ray /= np.linalg.norm(ray, axis=1, keepdims=True)
        radius = p[3] * d["scale"]
        along = np.sum(ray * centre, 1)
        disc = along**2 - (np.sum(centre * centre, 1) - radius**2)
        hit = ray * (along - np.sqrt(np.maximum(disc, 0.0)))[:, None]  # near side (closest point if missed)
        optical = hit - centre
        optical /= np.linalg.norm(optical, axis=1, keepdims=True)
        visual_head = _turn(np.einsum("nji,nj->ni", d["R"], optical), p[4 + 2 * k], p[5 + 2 * k])
        visual = np.einsum("nij,nj->ni", d["R"], visual_head)
        lam = -centre[:, 2] / np.where(visual[:, 2] < -1e-9, visual[:, 2], np.nan)  # toward the screen (z = 0)
        out.append(screen.camera_to_norm(centre + visual * lam[:, None]))
    return 0.5 * (out[0] + out[1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sessions", type=int, default=12)
    ap.add_argument("--start", type=int, default=0)
    ap.add_argument("--painted", action="store_true", help="calibration_correction.py --painted's sessions")
    ap.add_argument("--true-iris", action="store_true", help="the renderer's iris projections instead of MediaPipe's")
    a = ap.parse_args()

    from webeyetrack.geometry.face_model import FaceModel
    from webeyetrack.geometry.screen import Screen
    from webeyetrack.tracker import Tracker
    from webeyetrack.tracker.io import read_video

    cc = _cc()
    verts = FaceModel.load().vertices
    rows = []
    for i in range(a.start, a.start + a.sessions):
        _, script = cc.session_script(i, "cycle", a.painted)
        sdir = ROOT / "build" / "bench" / "correction" / f"{i}-{script['subject']}"
        if not (sdir / "truth.csv").exists():
            raise SystemExit(f"{sdir} is not rendered: run benchmarks/calibration_correction.py first")
        sc = script["screen"]
        screen = Screen(width_cm=sc["width_cm"], height_cm=sc["height_cm"], camera_offset_cm=sc["camera_offset_cm"])
        size = np.array([sc["width_cm"], sc["height_cm"]])
        focal = 320 / np.tan(np.radians(30))  # the sessions' 60 deg field of view at 640 px
        tracker = Tracker(model_dir=str(ROOT / "models_tfjs" / "blazegaze"), screen=screen, focal_px=focal)
        _, frames = read_video(sdir / "session.webm")
        t, keep, rot, trans, scale, iris = [], [], [], [], [], []
        try:
            for _, tms, rgb in tqdm(frames, desc=f"session {i} landmarks", unit="frame", leave=False):
                geom = tracker._configure(rgb.shape[1], rgb.shape[0])  # as Tracker.measure (tracker_bench.py too)
                lm = tracker.landmarker.detect(rgb)
                f = geom.process(lm.landmarks_px if lm.face_present else None, None, lm.num_faces)
                ok = f.status == "ok" and f.recon is not None and f.eye_state == "open"
                t.append(tms)
                keep.append(ok)
                rot.append(f.recon.R if ok else np.eye(3))
                trans.append(f.recon.t_cm if ok else np.zeros(3))
                scale.append(f.recon.scale if ok else 1.0)
                iris.append(lm.landmarks_px[[468, 473], :2] if ok else np.zeros((2, 2)))
        finally:
            tracker.close()
        truth = list(csv.DictReader(open(sdir / "truth.csv")))
        if a.true_iris:
            iris = [[[float(r["iris_right_u"]), float(r["iris_right_v"])], [float(r["iris_left_u"]), float(r["iris_left_v"])]]
                    for r in truth]
        t, keep = np.asarray(t), np.asarray(keep)
        intr = geom.intrinsics
        frames_d = {"R": np.asarray(rot), "t": np.asarray(trans), "scale": np.asarray(scale), "iris": np.asarray(iris, float)}
        cal, val = cc.windows(truth, "calibration"), cc.windows(truth, "validation")
        phases = sorted({w["phase_index"] for w in val})
        in_cal = [(np.where((t >= w["from"] - 1e-6) & (t <= w["to"] + 1e-6) & keep)[0], w["target"]) for w in cal]
        idx = np.concatenate([m for m, _ in in_cal])
        target = np.concatenate([np.tile(tg, (len(m), 1)) for m, tg in in_cal])
        sub = {k: v[idx] for k, v in frames_d.items()}
        per_dot = np.sqrt(len(idx) / len(cal))  # each dot weighs as one observation against the prior

        def residual(p, sub=sub, target=target, screen=screen, size=size, per_dot=per_dot, intr=intr):
            err = np.nan_to_num((predict(p, sub, screen, verts, intr) - target) * size, nan=50.0)
            return np.concatenate([err.ravel() / per_dot, (p - P0) / PRIOR_SD])

        p = least_squares(residual, P0, x_scale=PRIOR_SD).x
        xy = np.full((len(t), 2), np.nan)
        ok = np.where(keep)[0]
        xy[ok] = predict(p, {k: v[ok] for k, v in frames_d.items()}, screen, verts, intr)
        row = (cc.dot_accuracy(t, xy, cal, size),
               cc.dot_accuracy(t, xy, [w for w in val if w["phase_index"] == phases[0]], size),
               cc.dot_accuracy(t, xy, [w for w in val if w["phase_index"] == phases[-1]], size))
        rows.append(row)
        print(f"{i:2d} {script['subject']:18s} calibration {row[0]:5.2f}  still {row[1]:5.2f}  moved {row[2]:5.2f} cm   "
              f"offset {np.round(p[:3], 2)} radius {p[3]:.2f} kappa deg {np.round(np.degrees(p[4:]), 1)}", flush=True)
    r = np.asarray(rows)
    iris_src = "renderer's iris projections" if a.true_iris else "MediaPipe's iris landmarks"
    print(f"\n{len(rows)} sessions, {iris_src}: calibration / still / moved {r[:, 0].mean():.2f} / {r[:, 1].mean():.2f} / "
          f"{r[:, 2].mean():.2f} cm, moved / calibration {r[:, 2].mean() / r[:, 0].mean():.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
