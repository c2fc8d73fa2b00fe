"""Data-quality figures of a session: validation accuracy and precision (deg and cm), data loss
and effective sampling rate.

Geometry (stated in every report): the screen is ``W x H`` cm; a normalised offset ``dx`` is
``dx * W`` cm (``dy * H``). For degrees the eye is assumed on the normal through the screen centre
at the viewing distance ``D`` (measured by the gaze source when it reports one, else the study's
setting); the angle between two screen points p, q (cm from the centre) is the angle between the
rays (p, D) and (q, D). Accuracy = angle between the mean gaze and the target; precision =
RMS of sample-to-sample angles (RMS-S2S) and the RMS angular deviation from the mean (SD).
When the participant's physical screen size is unknown it is derived from CSS pixels at 96 px per
inch (the CSS reference), and the report says so (``screen_size_assumed``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from webeyetrack.server.schemas import PointError, ValidationSummary

CSS_PX_PER_CM = 96.0 / 2.54


@dataclass(frozen=True)
class ScreenGeometry:
    width_cm: float
    height_cm: float
    distance_cm: float
    assumed: bool

    @classmethod
    def from_session(cls, screen: dict, default_distance_cm: float, measured_distance_cm: float | None = None):
        w, h = screen.get("width_cm"), screen.get("height_cm")
        assumed = not (w and h)
        if assumed:
            w = float(screen.get("width_px", 1920)) / CSS_PX_PER_CM
            h = float(screen.get("height_px", 1080)) / CSS_PX_PER_CM
        d = measured_distance_cm or screen.get("viewing_distance_cm") or default_distance_cm
        return cls(float(w), float(h), float(d), assumed)

    def to_cm(self, xy_norm: np.ndarray) -> np.ndarray:
        """(N,2) normalised -> (N,2) cm from the screen centre (+x right, +y down)."""
        return np.asarray(xy_norm, dtype=float) * np.array([self.width_cm, self.height_cm])

    def rays(self, xy_norm: np.ndarray) -> np.ndarray:
        cm = self.to_cm(np.atleast_2d(xy_norm))
        return np.column_stack([cm, np.full(len(cm), self.distance_cm)])


def angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angles (deg) between rows of two (N,3) ray arrays."""
    cross = np.linalg.norm(np.cross(a, b), axis=1)
    dot = np.einsum("ij,ij->i", a, b)
    return np.degrees(np.arctan2(cross, dot))


def point_error(geo: ScreenGeometry, target: tuple[float, float], xy: np.ndarray) -> PointError:
    tx, ty = float(target[0]), float(target[1])
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if len(xy) == 0:
        return PointError(target_x=tx, target_y=ty, mean_x=None, mean_y=None, n_samples=0, accuracy_cm=None,
                          accuracy_deg=None, precision_rms_s2s_deg=None, precision_sd_deg=None)
    mean = xy.mean(axis=0)
    acc_cm = float(np.linalg.norm(geo.to_cm(mean - np.array([tx, ty]))))
    acc_deg = float(angle_deg(geo.rays(mean), geo.rays(np.array([tx, ty])))[0])
    rays = geo.rays(xy)
    s2s = float(np.sqrt(np.mean(angle_deg(rays[:-1], rays[1:]) ** 2))) if len(xy) > 1 else None
    sd = float(np.sqrt(np.mean(angle_deg(rays, np.repeat(geo.rays(mean), len(rays), axis=0)) ** 2)))
    return PointError(target_x=tx, target_y=ty, mean_x=float(mean[0]), mean_y=float(mean[1]), n_samples=len(xy),
                      accuracy_cm=acc_cm, accuracy_deg=acc_deg, precision_rms_s2s_deg=s2s, precision_sd_deg=sd)


def _mean(values) -> float | None:
    vals = [v for v in values if v is not None]
    return float(np.mean(vals)) if vals else None


def validation_summary(validation: dict, screen: dict, default_distance_cm: float) -> ValidationSummary:
    """Summarise a stored :class:`schemas.ValidationResult` (as a dict)."""
    geo = ScreenGeometry.from_session(screen, default_distance_cm, validation.get("viewing_distance_cm"))
    points = [
        point_error(geo, (p["target_x"], p["target_y"]), np.array([[s["x"], s["y"]] for s in p["samples"]]))
        for p in validation["points"]
    ]
    deg_per_cm = float(np.degrees(np.arctan2(1.0, geo.distance_cm)))  # near the screen centre

    def cm(v):
        return None if v is None else v / deg_per_cm

    s2s, sd = _mean(p.precision_rms_s2s_deg for p in points), _mean(p.precision_sd_deg for p in points)
    return ValidationSummary(
        accuracy_deg=_mean(p.accuracy_deg for p in points),
        accuracy_cm=_mean(p.accuracy_cm for p in points),
        precision_rms_s2s_deg=s2s,
        precision_rms_s2s_cm=cm(s2s),
        precision_sd_deg=sd,
        precision_sd_cm=cm(sd),
        viewing_distance_cm=geo.distance_cm,
        screen_width_cm=geo.width_cm,
        screen_height_cm=geo.height_cm,
        screen_size_assumed=geo.assumed,
        points=points,
    )


@dataclass(frozen=True)
class StreamQuality:
    n_samples: int
    n_valid: int
    data_loss_pct: float | None
    duration_s: float | None
    effective_rate_hz: float | None
    median_interval_ms: float | None


def stream_quality(t_ms: np.ndarray, valid: np.ndarray) -> StreamQuality:
    """Data loss (% of samples without gaze: missing x/y, eyes closed or face lost) and the
    effective sampling rate (valid samples per second of recording)."""
    t = np.asarray(t_ms, dtype=float)
    valid = np.asarray(valid, dtype=bool)
    n = len(t)
    if n == 0:
        return StreamQuality(0, 0, None, None, None, None)
    order = np.argsort(t, kind="stable")
    t = t[order]
    duration_s = float(t[-1] - t[0]) / 1000.0
    n_valid = int(valid.sum())
    rate = n_valid / duration_s if duration_s > 0 else None
    med = float(np.median(np.diff(t))) if n > 1 else None
    return StreamQuality(n, n_valid, 100.0 * (n - n_valid) / n, duration_s, rate, med)
