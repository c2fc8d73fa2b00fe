"""One Euro filter (Casiez, Roussel & Vogel, CHI 2012) with a reset after gaps.

Twin of ``web/src/tracker/one_euro.js`` (same maths, same defaults, parity-tested). Per axis:
``dx = (x - x_prev) / dt`` is low-passed at ``d_cutoff_hz``; the signal is low-passed at
``cutoff = min_cutoff_hz + beta * |dx_hat|`` with ``alpha(fc, dt) = 1 / (1 + 1 / (2 pi fc dt))``.
Units: x in normalised screen units, t in ms, cutoffs in Hz, beta in Hz per (normalised unit / s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class OneEuroOptions:
    min_cutoff_hz: float = 1.0  #: cutoff while still (lower = smoother, more lag)
    beta: float = 3.0  #: cutoff increase per normalised-unit/s of speed
    d_cutoff_hz: float = 1.0  #: cutoff of the speed estimate
    reset_after_ms: float = 250.0  #: a gap longer than this restarts the filter

    def __post_init__(self):
        for name in ("min_cutoff_hz", "d_cutoff_hz", "reset_after_ms"):
            if not getattr(self, name) > 0:
                raise ValueError(f"OneEuroOptions.{name} must be > 0")
        if not self.beta >= 0:
            raise ValueError("OneEuroOptions.beta must be >= 0")


def smoothing_alpha(fc_hz: float, dt_s: float) -> float:
    """Smoothing factor of a first-order low-pass at ``fc_hz`` for a step of ``dt_s`` seconds."""
    tau = 1.0 / (2.0 * math.pi * fc_hz)
    return 1.0 / (1.0 + tau / dt_s)


class OneEuroFilter:
    """One Euro filter on a fixed-length vector (2 for a point of gaze)."""

    def __init__(self, options: OneEuroOptions | None = None):
        self.options = options or OneEuroOptions()
        self.reset()

    def reset(self) -> None:
        self.last_t: float | None = None
        self.x_hat: list[float] | None = None
        self.dx_hat: list[float] | None = None

    def filter(self, t_ms: float, x) -> list[float]:
        v = [float(a) for a in x]
        o = self.options
        if (self.last_t is None or self.x_hat is None or t_ms - self.last_t > o.reset_after_ms
                or t_ms <= self.last_t or len(self.x_hat) != len(v)):
            self.last_t, self.x_hat, self.dx_hat = t_ms, list(v), [0.0] * len(v)
            return list(v)
        dt = (t_ms - self.last_t) / 1000.0
        a_d = smoothing_alpha(o.d_cutoff_hz, dt)
        out = []
        for i, xi in enumerate(v):
            dx = (xi - self.x_hat[i]) / dt
            dx_hat = a_d * dx + (1 - a_d) * self.dx_hat[i]
            a = smoothing_alpha(o.min_cutoff_hz + o.beta * abs(dx_hat), dt)
            out.append(a * xi + (1 - a) * self.x_hat[i])
            self.dx_hat[i] = dx_hat
        self.x_hat, self.last_t = list(out), t_ms
        return out
