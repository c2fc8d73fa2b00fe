"""Data-quality figures of a session: validation accuracy and precision (deg and cm), data loss
and effective sampling rate.

Geometry (stated in every report): the screen is ``W x H`` cm; a normalised offset ``dx`` is
``dx * W`` cm (``dy * H``). For degrees the eye is assumed on the normal through the screen centre
at the viewing distance ``D`` (each sample's own eye-screen distance when it has one, else the
validation's measured distance, else the study's setting); the angle between two screen points p,
q (cm from the centre) is the angle between the rays (p, D) and (q, D). The figures themselves are
the tracker's: :func:`webeyetrack.tracker.metrics.validation_metrics` (accuracy = mean offset of
each sample from the target; precision = RMS sample to sample and SD around the centroid), so a
session's report and the tracker's ``validate()`` agree on the same samples.
When the participant's physical screen size is unknown it is derived from CSS pixels at 96 px per
inch (the CSS reference), and the report says so (``screen_size_assumed``).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
from webeyetrack.server.schemas import PointError, ValidationSummary

from webeyetrack.tracker.metrics import validation_metrics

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


def validation_summary(validation: dict, screen: dict, default_distance_cm: float) -> ValidationSummary:
    """Summarise a stored :class:`schemas.ValidationResult` (as a dict) with the tracker's metric."""
    geo = ScreenGeometry.from_session(screen, default_distance_cm, validation.get("viewing_distance_cm"))
    metric_screen = SimpleNamespace(width_cm=geo.width_cm, height_cm=geo.height_cm,
                                    width_px=float(screen.get("width_px") or 1920),
                                    height_px=float(screen.get("height_px") or 1080))
    points = [((p["target_x"], p["target_y"]),
               [{"state": s.get("state", "ok"), "x": s.get("x"), "y": s.get("y"), "distance_cm": s.get("distance_cm")}
                for s in p["samples"]])
              for p in validation["points"]]
    r = validation_metrics(points, metric_screen, default_distance_cm=geo.distance_cm)
    errors = [PointError(target_x=p["target"][0], target_y=p["target"][1],
                         mean_x=p["centroid"][0] if p["centroid"] else None,
                         mean_y=p["centroid"][1] if p["centroid"] else None,
                         n_samples=p["samples"], n_valid=p["valid"], data_loss_pct=p["data_loss_pct"],
                         accuracy_cm=p["accuracy"]["cm"], accuracy_deg=p["accuracy"]["deg"],
                         precision_rms_s2s_deg=p["precision"]["deg"], precision_sd_deg=p["precision_sd"]["deg"])
              for p in r["points"]]
    o = r["overall"]
    return ValidationSummary(
        accuracy_deg=o["accuracy"]["deg"],
        accuracy_cm=o["accuracy"]["cm"],
        precision_rms_s2s_deg=o["precision"]["deg"],
        precision_rms_s2s_cm=o["precision"]["cm"],
        precision_sd_deg=o["precision_sd"]["deg"],
        precision_sd_cm=o["precision_sd"]["cm"],
        data_loss_pct=o["data_loss_pct"],
        viewing_distance_cm=geo.distance_cm,
        screen_width_cm=geo.width_cm,
        screen_height_cm=geo.height_cm,
        screen_size_assumed=geo.assumed,
        points=errors,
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


def exclusion_reasons(q: dict, ex) -> list[str]:
    """Why a session breaks the study's :class:`schemas.ExclusionSettings` (empty: included).
    ``q`` has status, accuracy_deg, precision_rms_s2s_deg, data_loss_pct, effective_sampling_rate_hz
    and has_validation."""
    out = []
    if ex.require_completed and q["status"] != "completed":
        out.append(f"status {q['status']}")
    if not q["has_validation"]:
        if ex.require_validation:
            out.append("no validation")
    else:
        acc, prec = q["accuracy_deg"], q["precision_rms_s2s_deg"]
        if ex.max_accuracy_deg is not None and (acc is None or acc > ex.max_accuracy_deg):
            out.append("no valid validation samples" if acc is None
                       else f"accuracy {acc:.2f}° > {ex.max_accuracy_deg:g}°")
        if ex.max_precision_deg is not None and prec is not None and prec > ex.max_precision_deg:
            out.append(f"precision {prec:.2f}° > {ex.max_precision_deg:g}°")
    loss, rate = q["data_loss_pct"], q["effective_sampling_rate_hz"]
    if ex.max_data_loss_pct is not None and (loss is None or loss > ex.max_data_loss_pct):
        out.append("no samples" if loss is None else f"data loss {loss:.1f}% > {ex.max_data_loss_pct:g}%")
    if ex.min_sampling_rate_hz is not None and loss is not None and (rate is None or rate < ex.min_sampling_rate_hz):
        out.append(f"rate {0.0 if rate is None else rate:.1f} Hz < {ex.min_sampling_rate_hz:g} Hz")
    return out
