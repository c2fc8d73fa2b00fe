"""Calibration sample collection. Twin of ``web/src/tracker/calibration.js`` (same defaults):
samples of a window are the buffered frames inside it that are usable (geometry 'ok', eyes open)
and still (face-origin speed < ``max_head_speed_cm_s``, rotation speed < ``max_head_rot_deg_s``
relative to the previous frame), and on the fixation: the eyes' binocular iris offset (eye frame,
per eye width; ``FrameFeatures.eye_features``) within ``max_iris_deviation`` of the window's median,
which drops frames in which the eyes had not yet landed on the dot or glanced away. At most
``max_samples_per_point`` are kept, evenly spread."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class CalibrationOptions:
    buffer_ms: float = 10000.0
    max_buffer_frames: int = 3000  #: at most this many frames (100 s at 30 fps), whatever the clock does
    max_head_speed_cm_s: float = 6.0
    max_head_rot_deg_s: float = 25.0
    max_samples_per_point: int = 10
    click_window_ms: float = 500.0
    click_ttl_ms: float = 60000.0
    click_cap: int = 20
    #: at most this many window points (the oldest go first): a long session that adds points for
    #: drift checks without resetting keeps a bounded set (and a bounded personalisation cost)
    max_points: int = 64
    max_iris_deviation: float = 0.06


@dataclass
class FrameRecord:
    t: float
    usable: bool
    face_origin_cm: tuple[float, float, float] | None
    angles_deg: tuple[float, float, float] | None
    payload: Any = None
    still: bool = False
    #: binocular mean iris offset (x, y) in the eye frame, per eye width (None when not measured)
    iris: tuple[float, float] | None = None


@dataclass
class CalibrationPoint:
    target: tuple[float, float]
    records: list[FrameRecord] = field(default_factory=list)
    source: str = "window"
    t: float = 0.0


def evenly_spaced(items: list, k: int) -> list:
    if len(items) <= k:
        return list(items)
    return [items[int(math.floor((i + 0.5) * len(items) / k))] for i in range(k)]


def binocular_iris(eye_features) -> tuple[float, float] | None:
    """Mean of the two eyes' iris offsets from ``FrameFeatures.eye_features`` (None if absent)."""
    if eye_features is None:
        return None
    rx, ry, lx, ly = (float(v) for v in eye_features[:4])
    return (0.5 * (rx + lx), 0.5 * (ry + ly))


def on_fixation(frames: list[FrameRecord], max_dev: float) -> list[FrameRecord]:
    """The frames whose iris offset is within ``max_dev`` (max of |dx|, |dy|) of the median of all
    of them: the fixation the window is mostly made of. Frames without an iris offset are kept."""
    irises = [f.iris for f in frames if f.iris is not None]
    if len(irises) < 3:
        return list(frames)
    mx = sorted(i[0] for i in irises)
    my = sorted(i[1] for i in irises)
    med = (_median(mx), _median(my))
    return [f for f in frames if f.iris is None
            or max(abs(f.iris[0] - med[0]), abs(f.iris[1] - med[1])) <= max_dev]


def _median(sorted_vals: list[float]) -> float:
    n = len(sorted_vals)
    return sorted_vals[n // 2] if n % 2 else 0.5 * (sorted_vals[n // 2 - 1] + sorted_vals[n // 2])


class CalibrationCollector:
    def __init__(self, options: CalibrationOptions | None = None):
        self.options = options or CalibrationOptions()
        self.frames: list[FrameRecord] = []
        self.points: list[CalibrationPoint] = []
        self.clicks: list[CalibrationPoint] = []
        # Frames outside the rolling buffer are still needed by offline tracking (`webeyetrack
        # track` knows all windows up front): keep_all=True disables the pruning.
        self.keep_all = False

    def add_frame(self, rec: FrameRecord) -> FrameRecord:
        prev = self.frames[-1] if self.frames else None
        still = False
        if (rec.usable and prev is not None and prev.usable and rec.t > prev.t and rec.face_origin_cm
                and prev.face_origin_cm and rec.angles_deg and prev.angles_deg):
            dt = (rec.t - prev.t) / 1000.0
            speed = math.dist(rec.face_origin_cm, prev.face_origin_cm) / dt
            rot = max(abs(a - b) for a, b in zip(rec.angles_deg, prev.angles_deg, strict=True)) / dt
            still = speed < self.options.max_head_speed_cm_s and rot < self.options.max_head_rot_deg_s
        rec.still = still
        self.frames.append(rec)
        if not self.keep_all:
            cutoff = rec.t - self.options.buffer_ms
            drop = max(0, len(self.frames) - self.options.max_buffer_frames)
            while drop < len(self.frames) and self.frames[drop].t < cutoff:
                drop += 1
            if drop:
                del self.frames[:drop]
        return rec

    def samples_in(self, from_ms: float, to_ms: float) -> list[FrameRecord]:
        if not to_ms >= from_ms:
            raise ValueError(f"calibration window must have to_ms >= from_ms ({from_ms}, {to_ms})")
        inside = [f for f in self.frames if from_ms <= f.t <= to_ms and f.usable and f.still]
        return evenly_spaced(on_fixation(inside, self.options.max_iris_deviation), self.options.max_samples_per_point)

    def add_calibration_point(self, target, from_ms: float, to_ms: float) -> CalibrationPoint:
        p = CalibrationPoint((float(target[0]), float(target[1])), self.samples_in(from_ms, to_ms), "window", to_ms)
        if p.records:
            self.points.append(p)
            if len(self.points) > self.options.max_points:
                del self.points[: len(self.points) - self.options.max_points]
        return p

    def add_click(self, target, t_ms: float) -> CalibrationPoint:
        p = CalibrationPoint((float(target[0]), float(target[1])),
                             self.samples_in(t_ms - self.options.click_window_ms, t_ms), "click", t_ms)
        if p.records:
            self.clicks.append(p)
            self.prune_clicks(t_ms)
        return p

    def prune_clicks(self, now_ms: float) -> None:
        self.clicks = [c for c in self.clicks if now_ms - c.t <= self.options.click_ttl_ms]
        if len(self.clicks) > self.options.click_cap:
            del self.clicks[: len(self.clicks) - self.options.click_cap]

    def active_points(self, now_ms: float) -> list[CalibrationPoint]:
        self.prune_clicks(now_ms)
        return [*self.points, *self.clicks]

    def clear_points(self) -> None:
        self.points, self.clicks = [], []
