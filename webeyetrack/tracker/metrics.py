"""Validation metrics (accuracy = mean offset, precision = RMS sample to sample; cm, deg, px; data
loss %). Twin of ``web/src/tracker/metrics.js`` — see there for the exact definitions."""

from __future__ import annotations

import math


def _mean(a):
    return sum(a) / len(a) if a else None


def validation_metrics(points, screen, default_distance_cm: float = 60.0) -> dict:
    """``points``: list of ``(target (x, y) normalised, samples)``; samples have ``state, x, y,
    face_distance_cm`` (GazeSample or objects with those attributes). Returns the same structure as
    the JS ``validationMetrics`` with snake_case keys."""
    if not points:
        raise ValueError("validation_metrics: no points")

    def cm(dx, dy):
        return math.hypot(dx * screen.width_cm, dy * screen.height_cm)

    def px(dx, dy):
        return math.hypot(dx * screen.width_px, dy * screen.height_px)

    def dist(s):
        d = getattr(s, "face_distance_cm", None)
        return d if d and d > 0 else default_distance_cm

    def rms(a):
        return math.sqrt(_mean([v * v for v in a])) if a else None

    reports, n_all, n_valid = [], 0, 0
    for target, samples in points:
        ok = [s for s in samples if s.state == "ok" and s.x is not None and s.y is not None]
        off = [(s.x - target[0], s.y - target[1], dist(s)) for s in ok]
        steps = [(b.x - a.x, b.y - a.y, dist(b)) for a, b in zip(ok, ok[1:], strict=False)]
        reports.append({
            "target": (float(target[0]), float(target[1])),
            "samples": len(samples), "valid": len(ok),
            "data_loss_pct": 100.0 * (len(samples) - len(ok)) / len(samples) if samples else 100.0,
            "accuracy": {"cm": _mean([cm(dx, dy) for dx, dy, _ in off]),
                         "deg": _mean([math.degrees(math.atan2(cm(dx, dy), d)) for dx, dy, d in off]),
                         "px": _mean([px(dx, dy) for dx, dy, _ in off])},
            "precision": {"cm": rms([cm(dx, dy) for dx, dy, _ in steps]),
                          "deg": rms([math.degrees(math.atan2(cm(dx, dy), d)) for dx, dy, d in steps]),
                          "px": rms([px(dx, dy) for dx, dy, _ in steps])},
        })
        n_all += len(samples)
        n_valid += len(ok)

    def over(key, unit):
        return _mean([r[key][unit] for r in reports if r[key][unit] is not None])

    return {
        "points": reports,
        "overall": {
            "accuracy": {u: over("accuracy", u) for u in ("cm", "deg", "px")},
            "precision": {u: over("precision", u) for u in ("cm", "deg", "px")},
            "data_loss_pct": 100.0 * (n_all - n_valid) / n_all if n_all else 100.0,
            "samples": n_all, "valid": n_valid,
        },
    }
