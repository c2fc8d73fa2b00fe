"""Validation metrics: the one definition of accuracy and precision that the tracker's
``validate()`` (``web/src/tracker/metrics.js``, this module's twin) and the study server's report
(``server/quality.py``, which calls this module) both use. Pinned by ``tests/golden/metrics_vectors.json``.

For one target t with valid samples s_1..s_n (state ``ok``, finite x and y; normalised screen
coordinates, centre 0, +x right, +y down):

* accuracy  = mean_i |s_i - t|                         (mean offset of each sample from the target)
* precision = sqrt(mean_i |s_i - s_{i-1}|^2), i = 2..n (RMS sample to sample, "RMS-S2S")
* precision_sd = sqrt(mean_i |s_i - c|^2)              (SD: RMS distance from the centroid c)

each in cm (on the screen: dx * width_cm, dy * height_cm), px, and degrees of visual angle. For
degrees the eye is on the normal through the screen centre at distance D_i (the sample's own
eye-screen distance when it has one, else ``default_distance_cm``); the angle between two screen
points p and q is the angle between the rays (p_cm, D_i) and (q_cm, D_i). Accuracy is the mean of
per-sample offsets (Holmqvist et al. 2011; the Tobii test method), not the offset of the mean gaze:
it is what a researcher's fixation-on-target criterion sees sample by sample.

data_loss_pct = 100 * (samples not valid) / (all samples) (100 when a target has no samples).
Overall accuracy and precisions are the means over the targets that have a value (each target
weighs the same); overall data loss is over all samples.
"""

from __future__ import annotations

import math

UNITS = ("cm", "deg", "px")


def _mean(a):
    return sum(a) / len(a) if a else None


def _rms(a):
    return math.sqrt(sum(v * v for v in a) / len(a)) if a else None


def _attr(s, *names):
    for n in names:
        v = s.get(n) if isinstance(s, dict) else getattr(s, n, None)
        if v is not None:
            return v
    return None


def ray_angle_deg(p, q, w_cm: float, h_cm: float, d_cm: float) -> float:
    """Angle (deg) at an eye ``d_cm`` in front of the screen centre between normalised points p, q."""
    a = (p[0] * w_cm, p[1] * h_cm, d_cm)
    b = (q[0] * w_cm, q[1] * h_cm, d_cm)
    cross = (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    return math.degrees(math.atan2(math.sqrt(cross[0] ** 2 + cross[1] ** 2 + cross[2] ** 2), dot))


def validation_metrics(points, screen, default_distance_cm: float = 60.0) -> dict:
    """``points``: list of ``(target (x, y) normalised, samples)``; a sample has ``state, x, y`` and
    optionally ``face_distance_cm`` (or ``distance_cm``), as attributes (GazeSample) or dict keys.
    ``screen`` has ``width_cm, height_cm, width_px, height_px``. Returns the same structure as the
    JS ``validationMetrics`` with snake_case keys (``precision`` = RMS-S2S, ``precision_sd``)."""
    if not points:
        raise ValueError("validation_metrics: no points")
    w_cm, h_cm, w_px, h_px = screen.width_cm, screen.height_cm, screen.width_px, screen.height_px

    def figures(pairs, reduce):
        """pairs: (p, q, D) -> {cm, deg, px} reduced over the pairs."""
        return {
            "cm": reduce([math.hypot((p[0] - q[0]) * w_cm, (p[1] - q[1]) * h_cm) for p, q, _ in pairs]),
            "deg": reduce([ray_angle_deg(p, q, w_cm, h_cm, d) for p, q, d in pairs]),
            "px": reduce([math.hypot((p[0] - q[0]) * w_px, (p[1] - q[1]) * h_px) for p, q, _ in pairs]),
        }

    reports, n_all, n_valid = [], 0, 0
    for target, samples in points:
        tgt = (float(target[0]), float(target[1]))
        ok = []
        for s in samples:
            x, y = _attr(s, "x"), _attr(s, "y")
            if _attr(s, "state") == "ok" and x is not None and y is not None and math.isfinite(x) and math.isfinite(y):
                d = _attr(s, "face_distance_cm", "distance_cm")
                ok.append(((float(x), float(y)), float(d) if d and d > 0 else float(default_distance_cm)))
        c = (_mean([p[0] for p, _ in ok]), _mean([p[1] for p, _ in ok])) if ok else None
        reports.append({
            "target": tgt,
            "samples": len(samples), "valid": len(ok),
            "centroid": c,
            "data_loss_pct": 100.0 * (len(samples) - len(ok)) / len(samples) if samples else 100.0,
            "accuracy": figures([(p, tgt, d) for p, d in ok], _mean),
            "precision": figures([(b[0], a[0], b[1]) for a, b in zip(ok, ok[1:], strict=False)], _rms),
            "precision_sd": figures([(p, c, d) for p, d in ok], _rms),
        })
        n_all += len(samples)
        n_valid += len(ok)

    def over(key, unit):
        return _mean([r[key][unit] for r in reports if r[key][unit] is not None])

    return {
        "points": reports,
        "overall": {
            **{k: {u: over(k, u) for u in UNITS} for k in ("accuracy", "precision", "precision_sd")},
            "data_loss_pct": 100.0 * (n_all - n_valid) / n_all if n_all else 100.0,
            "samples": n_all, "valid": n_valid,
        },
    }
