"""Head pose and distance in sessions (issue #13): every estimator on the frames of the rendered
sessions of ``calibration_correction.py``, where the face looks at the screen below the camera as a
participant's does, with each frame's true pose from the session's ``truth.csv``.

    .venv/bin/python benchmarks/headpose_sessions.py [--renders build/bench/correction] [--sessions 0-23]
        [--out docs/headpose/sessions]

``headpose_accuracy.py`` measures the estimators on single renders over a wide pose range (yaw +-25,
pitch +-15 deg) with the eyes on the camera; here the poses are a session's (near frontal, a head
move of 3-7 cm and 5-10 deg) and the eyes look at screen dots, so the lids sit lower over the iris.
Estimators, all on the same MediaPipe landmarks of every frame (cached once per session in
``RENDERS/<session>/landmarks.npz``):

* ``paper, tracked``: ``FrameGeometry`` with method "paper" (the paper's estimator, the
  geometry's default when no model card names one);
* ``perspective, tracked``: ``FrameGeometry`` with method "perspective": the shipped model's card
  (``geometry.head_pose_method``), so what the tracker feeds the model and reports as the head pose
  and ``faceDistanceCm``;
* ``naive PnP``: ``headpose_accuracy.naive_pnp`` (cv2.solvePnP of the canonical face, per-frame
  iris depth), the baseline issue #13 names.

Per estimator and per kind of face (painted: built from neither photo; photo: the two photos'
variations): rotation error (angle of R_est R_true^T) median / p90, the error of the distance
camera -> face origin (``faceDistanceCm``) median, the share of frames within 5 %, its signed median
(bias, + = too far), and per session the median |bias| and the frame-to-frame sd. Prints a markdown
table and writes ``OUT/headpose_sessions.json`` and ``OUT/headpose_sessions.png`` (CDFs).
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

sys.path.insert(0, str(Path(__file__).resolve().parent))
from headpose_accuracy import naive_pnp, rotation_error_deg  # noqa: E402

from webeyetrack.geometry.camera import Intrinsics  # noqa: E402
from webeyetrack.geometry.face_model import FaceModel  # noqa: E402
from webeyetrack.geometry.frame import FrameGeometry  # noqa: E402
from webeyetrack.geometry.head_pose import MeasurementError, rotation_from_euler_deg  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ESTIMATORS = ("paper, tracked", "perspective, tracked", "naive PnP")


def session_intrinsics(d: Path) -> Intrinsics:
    """The true camera of a rendered session, from the ``session.json`` the renderer writes."""
    meta = json.loads((d / "session.json").read_text())
    return Intrinsics.from_focal(int(meta["width"]), int(meta["height"]), float(meta["focal_px"]))


def session_landmarks(d: Path) -> np.ndarray:
    """(frames, 478, 3) MediaPipe landmarks of ``d/session.webm`` (NaN where no face), cached in
    ``d/landmarks.npz`` next to the video (the video is the cache key: rerendered, recomputed)."""
    from webeyetrack.landmarks import FaceLandmarker
    from webeyetrack.tracker.io import read_video

    cache, video = d / "landmarks.npz", d / "session.webm"
    if cache.exists() and cache.stat().st_mtime >= video.stat().st_mtime:
        return np.load(cache)["landmarks"]
    _, frames = read_video(video)
    out = []
    with FaceLandmarker(static_image_mode=False, max_num_faces=1) as lmk:
        for _, _, rgb in tqdm(frames, desc=f"{d.name} landmarks", unit="frame", leave=False):
            r = lmk.detect(rgb)
            out.append(np.full((478, 3), np.nan) if r.landmarks_px is None else r.landmarks_px)
    arr = np.asarray(out, dtype=np.float64)
    np.savez_compressed(cache, landmarks=arr)
    return arr


def true_poses(d: Path) -> list[tuple[np.ndarray, np.ndarray]]:
    """(R head -> camera, face origin cm) of every frame, from the session's truth.csv."""
    rows = list(csv.DictReader(open(d / "truth.csv")))
    return [(rotation_from_euler_deg(*(float(r[k]) for k in ("head_yaw_deg", "head_pitch_deg", "head_roll_deg"))),
             np.array([float(r[k]) for k in ("face_origin_x_cm", "face_origin_y_cm", "face_origin_z_cm")])) for r in rows]


def measure_session(d: Path, fm: FaceModel) -> dict[str, dict[str, list[float]]]:
    """Per estimator: per-frame rotation error (deg) and signed relative distance error."""
    lm_all = session_landmarks(d)
    truth = true_poses(d)
    intr = session_intrinsics(d)
    geos = {"paper, tracked": FrameGeometry(intr, fm, head_pose_method="paper"),
            "perspective, tracked": FrameGeometry(intr, fm, head_pose_method="perspective")}
    out = {e: {"rot": [], "dist": []} for e in ESTIMATORS}
    for lm, (R_true, o_true) in zip(lm_all, truth, strict=False):
        if not np.isfinite(lm).all():
            continue
        est = {}
        for name, g in geos.items():
            f = g.process(lm)
            if f.status == "ok":
                est[name] = (np.asarray(f.recon.R), np.asarray(f.recon.face_origin_cm))
        try:
            est["naive PnP"] = naive_pnp(lm, intr, fm)
        except MeasurementError:
            pass
        for name, (R, o) in est.items():
            out[name]["rot"].append(rotation_error_deg(R, R_true))
            out[name]["dist"].append(float(np.linalg.norm(o) / np.linalg.norm(o_true) - 1.0))
    return out


def summarise(sessions: list[dict]) -> dict:
    """Pooled figures of a list of measure_session results, per estimator."""
    s = {}
    for e in ESTIMATORS:
        rot = np.concatenate([np.asarray(x[e]["rot"]) for x in sessions])
        dist = np.concatenate([np.asarray(x[e]["dist"]) for x in sessions])
        s[e] = {"frames": int(rot.size), "rotation_median_deg": float(np.median(rot)),
                "rotation_p90_deg": float(np.percentile(rot, 90)),
                "distance_error_median": float(np.median(np.abs(dist))), "distance_within_5pct": float(np.mean(np.abs(dist) < 0.05)),
                "distance_bias": float(np.median(dist)),
                "session_abs_bias_median": float(np.median([abs(np.median(x[e]["dist"])) for x in sessions])),
                "session_sd_median": float(np.median([np.std(x[e]["dist"]) for x in sessions]))}
    return s


def format_table(summary: dict[str, dict]) -> str:
    lines = ["| faces | estimator | rotation median / p90 (deg) | distance error median | within 5 % | bias | per session: abs bias / sd |",
             "|---|---|---|---|---|---|---|"]
    for kind, s in summary.items():
        for e in ESTIMATORS:
            v = s[e]
            lines.append(f"| {kind} | {e} | {v['rotation_median_deg']:.2f} / {v['rotation_p90_deg']:.2f} | "
                         f"{100 * v['distance_error_median']:.1f} % | {100 * v['distance_within_5pct']:.0f} % | "
                         f"{100 * v['distance_bias']:+.1f} % | {100 * v['session_abs_bias_median']:.1f} % / "
                         f"{100 * v['session_sd_median']:.1f} % |")
    return "\n".join(lines)


def plot(sessions: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for e in ESTIMATORS:
        rot = np.sort(np.concatenate([x[e]["rot"] for x in sessions]))
        dist = np.sort(100 * np.abs(np.concatenate([x[e]["dist"] for x in sessions])))
        a.plot(rot, np.linspace(0, 1, rot.size), label=e)
        b.plot(dist, np.linspace(0, 1, dist.size), label=e)
    a.set(xlabel="rotation error (deg)", ylabel="share of frames", xlim=(0, 10), title="head rotation")
    b.set(xlabel="|distance error| (%)", xlim=(0, 25), title="faceDistanceCm")
    for ax in (a, b):
        ax.grid(alpha=0.3)
        ax.legend()
    a.axvline(2.0, color="k", ls=":", lw=1)
    b.axvline(5.0, color="k", ls=":", lw=1)
    fig.suptitle(f"Head pose in {len(sessions)} rendered sessions (MediaPipe landmarks, true focal length)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--renders", type=Path, default=ROOT / "build" / "bench" / "correction",
                    help="calibration_correction.py's rendered sessions (render them with it first)")
    ap.add_argument("--sessions", default="0-23", help="session indices, e.g. 0-23 (both kinds of face)")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "headpose" / "sessions")
    a = ap.parse_args()
    lo, _, hi = a.sessions.partition("-")
    wanted = set(range(int(lo), int(hi or lo) + 1))
    dirs = sorted((d for d in a.renders.iterdir() if d.is_dir() and (d / "truth.csv").exists()
                   and int(d.name.split("-")[0]) in wanted), key=lambda d: (int(d.name.split("-")[0]), d.name))
    if not dirs:
        ap.error(f"no rendered sessions {a.sessions} in {a.renders}; run benchmarks/calibration_correction.py first")
    fm = FaceModel.load()
    per: dict[str, dict] = {}
    for d in tqdm(dirs, desc="sessions", unit="session"):
        per[d.name] = measure_session(d, fm)
    kinds = {"painted": [v for k, v in per.items() if "painted" in k], "photo": [v for k, v in per.items() if "painted" not in k]}
    summary = {f"{k} ({len(v)})": summarise(v) for k, v in kinds.items() if v}
    summary[f"all ({len(per)})"] = summarise(list(per.values()))
    print(format_table(summary))
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "headpose_sessions.json").write_text(json.dumps({"renders": str(a.renders), "sessions": sorted(per),
                                                               "summary": summary}, indent=2))
    plot(list(per.values()), a.out / "headpose_sessions.png")
    print(f"wrote {a.out / 'headpose_sessions.json'} and headpose_sessions.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
