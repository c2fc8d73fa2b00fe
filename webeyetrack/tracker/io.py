"""Files of ``webeyetrack track``: CALIB.csv (``t_start_ms,t_end_ms,x,y``; one row per calibration
point, normalised target), PRED.csv (``t_ms,x,y,state`` for every frame), and video decoding."""

from __future__ import annotations

import csv
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

CALIB_FIELDS = ("t_start_ms", "t_end_ms", "x", "y")
PRED_FIELDS = ("t_ms", "x", "y", "state")


class TrackInputError(Exception):
    """Bad input file (message names the file, the row and the problem)."""


@dataclass(frozen=True)
class CalibWindow:
    t_start_ms: float
    t_end_ms: float
    x: float
    y: float


def read_calib_csv(path: str | Path) -> list[CalibWindow]:
    p = Path(path)
    if not p.is_file():
        raise TrackInputError(f"{p}: no such calibration file")
    with p.open(newline="") as fh:
        rd = csv.DictReader(fh)
        if rd.fieldnames is None or [f.strip() for f in rd.fieldnames][:4] != list(CALIB_FIELDS):
            raise TrackInputError(f"{p}: header must be {','.join(CALIB_FIELDS)} (got {rd.fieldnames})")
        out = []
        for i, row in enumerate(rd, start=2):
            try:
                vals = [float(row[k]) for k in CALIB_FIELDS]
            except (TypeError, ValueError):
                raise TrackInputError(f"{p}:{i}: every field must be a number ({row})") from None
            if not all(math.isfinite(v) for v in vals):
                raise TrackInputError(f"{p}:{i}: non-finite value")
            w = CalibWindow(*vals)
            if w.t_start_ms < 0 or w.t_end_ms < 0:
                raise TrackInputError(f"{p}:{i}: negative time ({w.t_start_ms}, {w.t_end_ms}); times are ms from the video's start")
            if w.t_end_ms < w.t_start_ms:
                raise TrackInputError(f"{p}:{i}: t_end_ms < t_start_ms")
            if not (-0.5 <= w.x <= 0.5 and -0.5 <= w.y <= 0.5):
                raise TrackInputError(f"{p}:{i}: target ({w.x}, {w.y}) is not a normalised screen point in [-0.5, 0.5]")
            out.append(w)
    if not out:
        raise TrackInputError(f"{p}: no calibration rows")
    return out


def windows_after_end(windows: list[CalibWindow], last_frame_ms: float) -> list[CalibWindow]:
    """The calibration windows that start after the video's last frame (they can hold no sample)."""
    return [w for w in windows if w.t_start_ms > last_frame_ms]


def read_video(path: str | Path) -> tuple[float, Iterator[tuple[int, float, np.ndarray]]]:
    """``(fps, frames)``; frames yields ``(index, t_ms = index * 1000 / fps, rgb uint8)``."""
    import cv2

    p = Path(path)
    if not p.is_file():
        raise TrackInputError(f"{p}: no such video")
    cap = cv2.VideoCapture(str(p))
    ok, first = cap.read() if cap.isOpened() else (False, None)
    if not ok or first is None:
        cap.release()
        raise TrackInputError(f"{p}: cannot decode this video (OpenCV/FFmpeg read no frame)")
    fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
    if not (math.isfinite(fps) and 1.0 <= fps <= 1000.0):
        cap.release()
        raise TrackInputError(f"{p}: the container gives no usable frame rate ({fps})")

    def frames():
        try:
            k, frame = 0, first
            while frame is not None:
                yield k, k * 1000.0 / fps, cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)
                ok, frame = cap.read()
                frame = frame if ok else None
                k += 1
        finally:
            cap.release()

    return fps, frames()


def write_pred_csv(path: str | Path, samples) -> None:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with p.open("w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(PRED_FIELDS)
        for s in samples:
            wr.writerow([f"{s.t:.3f}", "" if s.x is None else f"{s.x:.6f}", "" if s.y is None else f"{s.y:.6f}", s.state])
