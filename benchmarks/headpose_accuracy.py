"""Head-pose accuracy of the geometry core on renders with a known pose (issue #2).

    .venv/bin/python benchmarks/headpose_accuracy.py [--n 300] [--seed 0] [--out docs/headpose]

Renders faces with the synthetic engine (webeyetrack.training.synth) over yaw +-25 deg,
pitch +-15 deg, distance 45-75 cm at a known focal length, runs MediaPipe and the geometry
exactly as at inference, and reports the rotation error (angle of R_est R_true^T) and the depth
error of the face origin (|z_est - z_true| / z_true), per frame and with the per-person face
scale estimated over time (FaceScaleEstimator fed with that subject's earlier frames), plus a
PNG of the errors against yaw, pitch and distance.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from tqdm import tqdm

from webeyetrack.geometry.camera import Intrinsics
from webeyetrack.geometry.face_model import FaceModel
from webeyetrack.geometry.frame import FrameGeometry
from webeyetrack.geometry.head_pose import MeasurementError, euler_angles_deg, reconstruct_face
from webeyetrack.landmarks import FaceLandmarker


def rotation_error_deg(A: np.ndarray, B: np.ndarray) -> float:
    c = (np.trace(A @ B.T) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def main() -> None:
    from webeyetrack.training.synth.sweep import render_pose_sweep

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--focal-px", type=float, default=600.0)
    ap.add_argument("--subjects", type=int, default=20)
    ap.add_argument("--out", type=Path, default=Path("docs/headpose"))
    args = ap.parse_args()

    fm = FaceModel.load()
    geos: dict[str, FrameGeometry] = {}
    rows, missed = [], 0
    with FaceLandmarker(static_image_mode=True) as lmk:
        sweep = render_pose_sweep(args.n, seed=args.seed, focal_px=args.focal_px, n_subjects=args.subjects)
        for img, lab in tqdm(sweep, total=args.n, unit="render"):
            intr = Intrinsics.from_focal(lab["width"], lab["height"], lab["focal_px"])
            res = lmk.detect(img)
            if not res.face_present:
                missed += 1
                continue
            R_true = np.array(lab["head_R"])
            o_true = np.array(lab["face_origin_cm"])
            try:
                single = reconstruct_face(res.landmarks_px, intr, fm)
            except MeasurementError:
                missed += 1
                continue
            geo = geos.setdefault(lab["subject"], FrameGeometry(intr, fm))
            tracked = geo.process(res.landmarks_px).recon
            yaw, pitch, roll = euler_angles_deg(R_true)
            rows.append(
                {
                    "subject": lab["subject"],
                    "yaw": yaw,
                    "pitch": pitch,
                    "roll": roll,
                    "z_true": float(o_true[2]),
                    "rot_err_deg": rotation_error_deg(single.R, R_true),
                    "depth_err_frame": abs(single.face_origin_cm[2] - o_true[2]) / o_true[2],
                    "depth_signed_frame": (single.face_origin_cm[2] - o_true[2]) / o_true[2],
                    "depth_err_tracked": abs(tracked.face_origin_cm[2] - o_true[2]) / o_true[2],
                    "origin_err_cm": float(np.linalg.norm(tracked.face_origin_cm - o_true)),
                    "est_euler": list(euler_angles_deg(single.R)),
                    "offset": R_true.T @ single.R,
                }
            )
    if not rows:
        raise SystemExit("no face detected in any render")
    a = {k: np.array([r[k] for r in rows]) for k in rows[0] if k not in ("subject", "est_euler", "offset")}
    # Split the rotation error into a constant offset per face (the head-frame convention of a face
    # whose shape differs from MediaPipe's canonical one; personal calibration absorbs it) and the
    # rest: the chordal mean of R_true^T R_est per subject, then the error left after removing it.
    offsets: dict[str, np.ndarray] = {}
    for subj in {r["subject"] for r in rows}:
        u, _, vt = np.linalg.svd(sum(r["offset"] for r in rows if r["subject"] == subj))
        offsets[subj] = u @ np.diag([1, 1, np.linalg.det(u @ vt)]) @ vt
    residual = np.array([rotation_error_deg(r["offset"], offsets[r["subject"]]) for r in rows])
    offset_size = np.array([rotation_error_deg(o, np.eye(3)) for o in offsets.values()])
    est = np.array([r["est_euler"] for r in rows])
    summary = {
        "renders": args.n,
        "measured": len(rows),
        "missed": missed,
        "focal_px": args.focal_px,
        "rotation_error_deg": {"median": float(np.median(a["rot_err_deg"])), "p90": float(np.percentile(a["rot_err_deg"], 90))},
        "per_face_offset_deg": {"median": float(np.median(offset_size)), "subjects": len(offsets)},
        "rotation_error_after_per_face_offset_deg": {"median": float(np.median(residual)), "p90": float(np.percentile(residual, 90))},
        "yaw_error_deg_median": float(np.median(np.abs(est[:, 0] - a["yaw"]))),
        "pitch_error_deg_median": float(np.median(np.abs(est[:, 1] - a["pitch"]))),
        "roll_error_deg_median": float(np.median(np.abs(est[:, 2] - a["roll"]))),
        "depth_error_per_frame": {"median": float(np.median(a["depth_err_frame"])), "p90": float(np.percentile(a["depth_err_frame"], 90))},
        "depth_bias_per_frame": float(np.median(a["depth_signed_frame"])),
        "depth_error_tracked_scale": {"median": float(np.median(a["depth_err_tracked"])), "p90": float(np.percentile(a["depth_err_tracked"], 90))},
        "face_origin_error_cm_median": float(np.median(a["origin_err_cm"])),
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "headpose_accuracy.json").write_text(json.dumps(summary, indent=2))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 3, figsize=(13, 7))
    for j, (k, lab) in enumerate((("yaw", "true yaw (deg)"), ("pitch", "true pitch (deg)"), ("z_true", "true distance (cm)"))):
        ax[0, j].scatter(a[k], a["rot_err_deg"], s=8)
        ax[0, j].set(xlabel=lab, ylabel="rotation error (deg)")
        ax[1, j].scatter(a[k], 100 * a["depth_signed_frame"], s=8, label="per frame")
        ax[1, j].scatter(a[k], 100 * (a["depth_err_tracked"]), s=8, alpha=0.6, label="|err|, tracked face scale")
        ax[1, j].set(xlabel=lab, ylabel="depth error (%)")
        ax[1, j].axhline(0, color="k", lw=0.5)
    ax[1, 0].legend()
    fig.suptitle(
        f"Head pose on {len(rows)} renders: median rotation error {summary['rotation_error_deg']['median']:.2f} deg, "
        f"median depth error {100 * summary['depth_error_tracked_scale']['median']:.1f} % (tracked scale)"
    )
    fig.tight_layout()
    fig.savefig(args.out / "headpose_accuracy.png", dpi=110)
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
