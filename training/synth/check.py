"""``webeyetrack synth check``: does MediaPipe see our renders the way it sees real faces?

Measured over random renders (yaw +-30 deg, pitch +-20 deg, eye-midpoint distance 40-80 cm, full
webcam degradation, eyes open):

* detection rate of :class:`webeyetrack.landmarks.FaceLandmarker` (static image mode);
* iris-centre error, MediaPipe (468 / 473) vs the rendered limbus centre, in px and in eye widths
  (true corner-to-corner distance in the image);
* mean landmark error over the 468 mesh points (eye widths) - the photo's own landmarks define the
  mesh, so this says how consistently MediaPipe re-finds them after re-posing;
* correlation, per axis, of MediaPipe's iris offset (:func:`webeyetrack.geometry.frame.iris_offsets`)
  with the true eye-in-head gaze angle, and the slope of MediaPipe's offset against the true
  (rendered) offset (1 = follows the eye fully);
* head-pose error of :func:`webeyetrack.geometry.head_pose.reconstruct_face` on MediaPipe's landmarks;
* render speed (frames/s, one thread) and a contact sheet of distinct subjects with the true
  (green cross) and detected (red circle) iris centres.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from webeyetrack.geometry.camera import Intrinsics
from webeyetrack.geometry.face_model import FaceModel
from webeyetrack.geometry.frame import iris_offsets
from webeyetrack.geometry.head_pose import MeasurementError, reconstruct_face

from .identity import subject_names
from .scene import FrameSampler, PoseRanges

#: Pass marks from issue #3.
TARGETS = {"detection_rate": 0.98, "iris_error_eye_widths_median": 0.05, "fps_per_core": 15.0}


def gaze_angles_head(R: np.ndarray, gaze_dir: np.ndarray) -> tuple[float, float]:
    """Eye-in-head gaze angles (deg): horizontal (+ towards head +x, image right for a frontal
    face) and vertical (+ down)."""
    g = np.asarray(R).T @ np.asarray(gaze_dir)
    return math.degrees(math.atan2(g[0], -g[2])), math.degrees(math.atan2(g[1], -g[2]))


def measure(n: int, seed: int = 0, n_subjects: int = 60, progress: bool = True) -> dict:
    """Detection / iris / landmark / head-pose statistics over ``n`` random renders."""
    from webeyetrack.landmarks import FaceLandmarker

    sampler = FrameSampler(seed=seed, n_subjects=n_subjects,
                           poses=PoseRanges(yaw=(-30, 30), pitch=(-20, 20), distance=(40, 80)),
                           degradation=1.0, blink_prob=0.0)
    fm = FaceModel.load()
    rows = []
    with FaceLandmarker(static_image_mode=True) as fl:
        for i in tqdm(range(n), desc="synth check", unit="frame", disable=not progress):
            img, lab, res = sampler.sample(frame=f"{i:06d}")
            det = fl.detect(img)
            yaw, pitch, _ = lab["head_euler_deg"]
            row = {"yaw": yaw, "pitch": pitch, "distance": lab["eye_centers_cm"]["right"][2], "detected": det.face_present}
            if det.face_present:
                lm = det.landmarks_px
                true3 = np.column_stack([res.mesh_px, np.zeros(478)])
                ew = np.mean(list(lab["eye_width_px"].values()))
                e_px = [float(np.linalg.norm(lm[c, :2] - lab["iris_px"][s])) for s, c in (("right", 468), ("left", 473))]
                R = np.asarray(lab["head_R"])
                gh = [gaze_angles_head(R, lab["gaze_dir"][s]) for s in ("right", "left")]
                row.update(
                    iris_err_px=float(np.mean(e_px)),
                    iris_err_ew=float(np.mean(e_px) / ew),
                    mesh_err_ew=float(np.mean(np.linalg.norm(lm[:468, :2] - res.mesh_px[:468], axis=1)) / ew),
                    mp_offset=iris_offsets(lm).tolist(),
                    true_offset=iris_offsets(true3).tolist(),
                    gaze_h=float(np.mean([g[0] for g in gh])),
                    gaze_v=float(np.mean([g[1] for g in gh])),
                )
                try:
                    intr = Intrinsics.from_focal(lab["width"], lab["height"], lab["focal_px"])
                    rec = reconstruct_face(lm, intr, fm)
                    cosang = (np.trace(rec.R.T @ R) - 1) / 2
                    row["head_rot_err_deg"] = math.degrees(math.acos(float(np.clip(cosang, -1, 1))))
                    row["face_origin_err_cm"] = float(np.linalg.norm(rec.face_origin_cm - np.asarray(lab["face_origin_cm"])))
                except MeasurementError:
                    pass
            rows.append(row)
    return summarise(rows)


def summarise(rows: list[dict]) -> dict:
    det = [r for r in rows if r["detected"]]
    out: dict = {"frames": len(rows), "detected": len(det), "detection_rate": len(det) / max(len(rows), 1)}
    if not det:
        return out
    out["iris_error_px_median"] = float(np.median([r["iris_err_px"] for r in det]))
    out["iris_error_eye_widths_median"] = float(np.median([r["iris_err_ew"] for r in det]))
    out["mesh_error_eye_widths_median"] = float(np.median([r["mesh_err_ew"] for r in det]))
    mp = np.array([r["mp_offset"] for r in det])
    tr = np.array([r["true_offset"] for r in det])
    gh = np.array([r["gaze_h"] for r in det])
    gv = np.array([r["gaze_v"] for r in det])
    mp_x, mp_y = mp[:, [0, 2]].mean(axis=1), mp[:, [1, 3]].mean(axis=1)
    tr_x, tr_y = tr[:, [0, 2]].mean(axis=1), tr[:, [1, 3]].mean(axis=1)

    def corr(a, b):
        return float(np.corrcoef(a, b)[0, 1]) if len(a) > 2 and np.std(a) > 0 and np.std(b) > 0 else float("nan")

    def slope(y, x):
        return float(np.polyfit(x, y, 1)[0]) if len(x) > 2 and np.std(x) > 0 else float("nan")

    out["iris_offset_gaze_corr"] = {"horizontal": corr(mp_x, gh), "vertical": corr(mp_y, gv)}
    out["true_offset_gaze_corr"] = {"horizontal": corr(tr_x, gh), "vertical": corr(tr_y, gv)}
    out["mp_vs_true_offset_slope"] = {"horizontal": slope(mp_x, tr_x), "vertical": slope(mp_y, tr_y)}
    hp = [r for r in det if "head_rot_err_deg" in r]
    if hp:
        out["head_rotation_error_deg_median"] = float(np.median([r["head_rot_err_deg"] for r in hp]))
        out["face_origin_error_cm_median"] = float(np.median([r["face_origin_err_cm"] for r in hp]))
    missed = [r for r in rows if not r["detected"]]
    out["missed_poses"] = [[round(r["yaw"], 1), round(r["pitch"], 1), round(r["distance"], 1)] for r in missed[:20]]
    out["_rows"] = rows
    return out


def render_speed(frames: int = 60, seed: int = 0) -> dict:
    """Frames per second of render + webcam degradation at 640x480 on one thread (per CPU
    second of this process, and per wall-clock second)."""
    prev = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        sampler = FrameSampler(seed=seed, n_subjects=8, degradation=1.0)
        for name in sampler.names:  # subjects are built once and cached; time the frames only
            sampler.subject(name)
        sampler.sample()
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(frames):
            sampler.sample()
        dt, dc = time.perf_counter() - t0, time.process_time() - c0
    finally:
        cv2.setNumThreads(prev)
    # CPU time of this process is the per-core cost even when other jobs share the machine.
    return {"frames": frames, "wall_seconds": dt, "cpu_seconds": dc, "fps_per_core": frames / dc,
            "fps_wall": frames / dt, "size": [640, 480]}


def contact_sheet(path: Path, n_subjects: int = 60, seed: int = 0, cols: int = 10, cell: int = 160,
                  progress: bool = True, identities: tuple[str, ...] | None = None) -> dict:
    """One render per distinct subject, cropped around the eyes-and-face, true iris centres as
    green crosses and MediaPipe's as red circles. Returns how many were detected. ``identities``:
    what the subjects cycle through (default: the two photos)."""
    from webeyetrack.landmarks import FaceLandmarker

    names = subject_names(n_subjects, *([tuple(identities)] if identities else []))
    sampler = FrameSampler(seed=seed + 1, subjects=tuple(names),
                           poses=PoseRanges(yaw=(-20, 20), pitch=(-12, 12), distance=(42, 55), x=(-4, 4), y=(0, 7)),
                           degradation=0.6)
    rows = math.ceil(n_subjects / cols)
    sheet = np.full((rows * cell, cols * cell, 3), 255, np.uint8)
    detected = 0
    with FaceLandmarker(static_image_mode=True) as fl:
        for i, name in enumerate(tqdm(names, desc="contact sheet", unit="subject", disable=not progress)):
            img, lab, res = sampler.sample(subject=name)
            det = fl.detect(img)
            mid = (np.asarray(lab["iris_px"]["right"]) + np.asarray(lab["iris_px"]["left"])) / 2
            half = int(2.2 * np.linalg.norm(np.subtract(lab["iris_px"]["right"], lab["iris_px"]["left"])))
            cx, cy = int(mid[0]), int(mid[1] + 0.35 * half)
            x0, y0 = cx - half, cy - half
            pad = cv2.copyMakeBorder(img, half, half, half, half, cv2.BORDER_CONSTANT, value=(0, 0, 0))
            crop = pad[y0 + half : y0 + 3 * half, x0 + half : x0 + 3 * half].copy()
            s = cell / crop.shape[0]
            crop = cv2.resize(crop, (cell, cell), interpolation=cv2.INTER_AREA)

            def to_cell(p, x0=x0, y0=y0, s=s):
                return int(round((p[0] - x0) * s)), int(round((p[1] - y0) * s))

            for side in ("right", "left"):
                cv2.drawMarker(crop, to_cell(lab["iris_px"][side]), (0, 200, 0), cv2.MARKER_CROSS, 9, 1)
            if det.face_present:
                detected += 1
                for c in (468, 473):
                    cv2.circle(crop, to_cell(det.landmarks_px[c]), 4, (230, 0, 0), 1, cv2.LINE_AA)
            else:
                cv2.putText(crop, "no face", (4, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (230, 0, 0), 1)
            cv2.rectangle(crop, (0, cell - 14), (cell, cell), (0, 0, 0), -1)
            cv2.putText(crop, name.replace("grace_hopper", "hopper"), (3, cell - 4), cv2.FONT_HERSHEY_SIMPLEX, 0.36,
                        (255, 255, 255), 1, cv2.LINE_AA)
            r, c = divmod(i, cols)
            sheet[r * cell : (r + 1) * cell, c * cell : (c + 1) * cell] = crop
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR))
    return {"subjects": n_subjects, "detected": detected, "path": str(path)}


def plot_iris_gaze(rows: list[dict], path: Path) -> None:
    """Scatter of MediaPipe's and the true iris offsets against the true gaze angle, per axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    det = [r for r in rows if r["detected"]]
    if not det:
        return
    mp = np.array([r["mp_offset"] for r in det])
    tr = np.array([r["true_offset"] for r in det])
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, key, cols, label in ((axes[0], "gaze_h", [0, 2], "horizontal"), (axes[1], "gaze_v", [1, 3], "vertical")):
        g = np.array([r[key] for r in det])
        ax.scatter(g, tr[:, cols].mean(axis=1), s=6, c="tab:green", label="rendered iris")
        ax.scatter(g, mp[:, cols].mean(axis=1), s=6, c="tab:red", label="MediaPipe iris")
        ax.set_xlabel(f"true eye-in-head gaze, {label} (deg)")
        ax.set_ylabel("iris offset from corner midpoint (eye widths)")
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle("Iris offset vs gaze on synthetic renders")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_check(out: Path, n: int = 300, seed: int = 0, sheet_subjects: int = 60, speed_frames: int = 60) -> dict:
    """Run everything, print a summary, write ``check.json``, ``contact_sheet.png`` and
    ``iris_vs_gaze.png`` into ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    speed = render_speed(speed_frames, seed)
    stats = measure(n, seed)
    rows = stats.pop("_rows", [])
    plot_iris_gaze(rows, out / "iris_vs_gaze.png")
    sheet = contact_sheet(out / "contact_sheet.png", sheet_subjects, seed)
    report = {"measurement": stats, "speed": speed, "contact_sheet": sheet, "targets": TARGETS,
              "command": f"webeyetrack synth check --n {n} --seed {seed} --sheet-subjects {sheet_subjects}"}
    report["pass"] = {
        "detection_rate": stats["detection_rate"] >= TARGETS["detection_rate"],
        "iris_error_eye_widths_median": stats.get("iris_error_eye_widths_median", 1.0) <= TARGETS["iris_error_eye_widths_median"],
        "fps_per_core": speed["fps_per_core"] >= TARGETS["fps_per_core"],
    }
    (out / "check.json").write_text(json.dumps(report, indent=2))
    _print(report)
    return report


def _print(rep: dict) -> None:
    from rich.console import Console
    from rich.table import Table

    m, s = rep["measurement"], rep["speed"]
    t = Table(title="webeyetrack synth check")
    t.add_column("measure")
    t.add_column("value", justify="right")
    t.add_column("target", justify="right")
    t.add_row("detection rate (yaw+-30, pitch+-20, 40-80 cm)", f"{m['detection_rate']:.1%} of {m['frames']}", ">= 98%")
    if "iris_error_px_median" in m:
        t.add_row("median iris-centre error", f"{m['iris_error_px_median']:.2f} px = {m['iris_error_eye_widths_median']:.3f} eye widths", "<= 0.05 eye widths")
        t.add_row("median mesh landmark error", f"{m['mesh_error_eye_widths_median']:.3f} eye widths", "")
        c = m["iris_offset_gaze_corr"]
        t.add_row("corr(MediaPipe iris offset, gaze) h / v", f"{c['horizontal']:.3f} / {c['vertical']:.3f}", "")
        c = m["mp_vs_true_offset_slope"]
        t.add_row("slope MediaPipe vs rendered iris offset h / v", f"{c['horizontal']:.2f} / {c['vertical']:.2f}", "1 = follows")
    if "head_rotation_error_deg_median" in m:
        t.add_row("head pose (reconstruct_face) median rotation error", f"{m['head_rotation_error_deg_median']:.2f} deg", "")
        t.add_row("face origin median error", f"{m['face_origin_error_cm_median']:.2f} cm", "")
    t.add_row("render speed, 640x480, 1 thread", f"{s['fps_per_core']:.1f} frames/CPU-s ({s['fps_wall']:.1f}/wall-s)", ">= 15")
    cs = rep["contact_sheet"]
    t.add_row("contact sheet", f"{cs['subjects']} subjects, {cs['detected']} detected -> {cs['path']}", ">= 50")
    Console().print(t)
