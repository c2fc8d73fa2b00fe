"""GazeCapture (Krafka et al. 2016) in its published layout.

    ROOT/00002/ ...              one folder per recording (subject session)
        frames/00000.jpg ...
        frames.json              list of frame file names
        dotInfo.json             DotNum, XPts, YPts (points from the screen's top-left, as shown),
                                 XCam, YCam (cm from the camera, x to the subject's right, y up),
                                 Time — one entry per frame
        screen.json              H, W (points), Orientation (1..4) per frame
        appleFace.json, appleLeftEye.json, appleRightEye.json   IsValid per frame (iOS detections)
        info.json                TotalFrames, Dataset ("train"/"val"/"test"), DeviceName

The screen's physical size comes from the data itself: per recording, XCam (cm) is a linear
function of XPts (points) with slope cm-per-point, so the screen is W * |slope| cm wide. Frames
where iOS found no face or eyes are skipped (as the published benchmarks do). ``pose_group`` is the
screen orientation (the phone is held differently in each).
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from .common import RawSample


def _json(path: Path):
    if not path.is_file():
        raise FileNotFoundError(f"GazeCapture: missing {path}")
    return json.loads(path.read_text())


def load_recording(rec: Path, require_valid: bool = True) -> Iterator[RawSample]:
    rec = Path(rec)
    frames = _json(rec / "frames.json")
    dots = _json(rec / "dotInfo.json")
    screen = _json(rec / "screen.json")
    valid = np.ones(len(frames), dtype=bool)
    if require_valid:
        for name in ("appleFace.json", "appleLeftEye.json", "appleRightEye.json"):
            valid &= np.asarray(_json(rec / name)["IsValid"], dtype=bool)
    xp, yp = np.asarray(dots["XPts"], float), np.asarray(dots["YPts"], float)
    xc, yc = np.asarray(dots["XCam"], float), np.asarray(dots["YCam"], float)
    W, H = np.asarray(screen["W"], float), np.asarray(screen["H"], float)
    orient = np.asarray(screen["Orientation"], int)
    if not (len(frames) == len(xp) == len(W)):
        raise ValueError(f"{rec}: frames.json, dotInfo.json and screen.json lengths differ")
    # cm per point from the recording itself (least squares through both axes)
    dx, dy = xp - xp.mean(), yp - yp.mean()
    denom = float((dx * dx).sum() + (dy * dy).sum())
    cm_per_pt = float(abs((dx * (xc - xc.mean())).sum()) + abs((dy * (yc - yc.mean())).sum())) / denom if denom else 0.0
    if cm_per_pt <= 0:
        raise ValueError(f"{rec}: cannot infer the screen scale (all dots at one place)")
    for i, name in enumerate(frames):
        if not valid[i]:
            continue
        yield RawSample(
            dataset="gazecapture", subject=rec.name, frame_id=i,
            target_norm=np.array([xp[i] / W[i], yp[i] / H[i]]) - 0.5,
            screen_cm=np.array([W[i], H[i]]) * cm_per_pt,
            image_path=rec / "frames" / name,
            # camera frame (OpenCV, camera facing the subject): subject's right = -x, down = +y
            target_camera_cm=np.array([-xc[i], -yc[i], 0.0]),
            pose_group=int(orient[i]),
        )


def load(root: str | Path, split: str | None = None) -> Iterator[RawSample]:
    """All recordings under ``root`` (optionally only those whose info.json Dataset == ``split``)."""
    root = Path(root)
    recs = sorted(p for p in root.iterdir() if p.is_dir() and (p / "frames.json").exists())
    if not recs:
        raise FileNotFoundError(f"GazeCapture: no recording folders with frames.json under {root}")
    for rec in recs:
        if split is not None and _json(rec / "info.json").get("Dataset") != split:
            continue
        yield from load_recording(rec)
