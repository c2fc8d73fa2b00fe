"""Online I-VT fixation detection. Twin of ``web/src/tracker/fixation.js``.

Angular velocity between consecutive valid samples ``v = atan2(|p_i - p_{i-1}|_cm, D) / dt``
(deg/s; p the on-screen gaze in cm, D the face distance in cm). Samples below
``velocity_threshold_deg_s`` are fixation samples; a run of them becomes a fixation ('start' event,
new id) once it lasts ``min_duration_ms``; it ends ('end') at the first faster sample or when no
valid sample arrived for more than ``max_gap_ms``. Defaults follow the Tobii I-VT filter (Olsen 2012).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from webeyetrack.geometry.screen import Screen


@dataclass(frozen=True)
class FixationOptions:
    velocity_threshold_deg_s: float = 30.0
    min_duration_ms: float = 60.0
    max_gap_ms: float = 75.0
    default_distance_cm: float = 60.0

    def __post_init__(self):
        for k, v in self.__dict__.items():
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"FixationOptions.{k} must be > 0")


@dataclass
class FixationEvent:
    type: str  #: 'start' | 'end'
    id: int
    t: float  #: ms: start time for 'start', last fixation sample for 'end'
    start_ms: float
    duration_ms: float
    x: float  #: centroid so far, normalised
    y: float
    samples: int


def angular_velocity_deg_s(a, b, dt_ms: float, distance_cm: float, screen: Screen) -> float:
    dx = (b[0] - a[0]) * screen.width_cm
    dy = (b[1] - a[1]) * screen.height_cm
    return math.degrees(math.atan2(math.hypot(dx, dy), distance_cm)) / (dt_ms / 1000.0)


class FixationDetector:
    def __init__(self, options: FixationOptions | None = None, screen: Screen | None = None):
        self.options = options or FixationOptions()
        self.screen = screen or Screen()
        self.next_id = 1
        self.reset()

    def reset(self) -> None:
        self.last: tuple[float, float, float] | None = None  # (t, x, y)
        self.run: dict | None = None

    @property
    def current_id(self) -> int | None:
        return self.run["id"] if self.run else None

    def push(self, t_ms: float, x: float | None, y: float | None, distance_cm: float | None = None):
        """Feed one sample (x = y = None when invalid). Returns ``(fixation_id, events)``."""
        events: list[FixationEvent] = []
        o = self.options
        valid = x is not None and y is not None and math.isfinite(x) and math.isfinite(y)
        if self.last is not None and t_ms - self.last[0] > o.max_gap_ms:
            self._end(events)
            self.last = None
        if not valid:
            return self.current_id, events
        d = distance_cm if distance_cm and distance_cm > 0 else o.default_distance_cm
        if self.last is None:
            self.run = self._new_run(t_ms, x, y)
        else:
            v = angular_velocity_deg_s(self.last[1:], (x, y), t_ms - self.last[0], d, self.screen)
            if v < o.velocity_threshold_deg_s and self.run is not None:
                r = self.run
                r["last_ms"] = t_ms
                r["sx"] += x
                r["sy"] += y
                r["n"] += 1
            else:
                self._end(events)
                self.run = self._new_run(t_ms, x, y)
        self.last = (t_ms, x, y)
        r = self.run
        if r is not None and r["id"] is None and r["last_ms"] - r["start_ms"] >= o.min_duration_ms:
            r["id"] = self.next_id
            self.next_id += 1
            events.append(self._event("start", r, r["start_ms"]))
        return self.current_id, events

    def flush(self) -> list[FixationEvent]:
        events: list[FixationEvent] = []
        self._end(events)
        self.last = None
        return events

    @staticmethod
    def _new_run(t, x, y) -> dict:
        return {"start_ms": t, "last_ms": t, "sx": x, "sy": y, "n": 1, "id": None}

    def _end(self, events) -> None:
        if self.run is not None and self.run["id"] is not None:
            events.append(self._event("end", self.run, self.run["last_ms"]))
        self.run = None

    @staticmethod
    def _event(kind: str, r: dict, t: float) -> FixationEvent:
        return FixationEvent(kind, r["id"], t, r["start_ms"], r["last_ms"] - r["start_ms"],
                             r["sx"] / r["n"], r["sy"] / r["n"], r["n"])
