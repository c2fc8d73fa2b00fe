"""Golden vectors for the validation metric (accuracy, precision RMS-S2S and SD; cm, deg, px; data loss).

    .venv/bin/python tests/golden/make_metrics_vectors.py

Writes ``tests/golden/metrics_vectors.json``. The expected figures are computed here with numpy,
independently of ``webeyetrack/tracker/metrics.py`` (the definition is in that module's docstring),
so the tests that read this file check both implementations against a third:
``tests/tracker/test_metrics_golden.py`` (Python tracker metric and the server report) and
``web/test/unit/metrics_golden.test.js`` (the browser tracker's ``validationMetrics``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

OUT = Path(__file__).resolve().parent / "metrics_vectors.json"
STATES = ["ok", "blink", "noFace", "uncalibrated"]


def expected(case: dict) -> dict:
    sc = case["screen"]
    w, h, wp, hp = sc["width_cm"], sc["height_cm"], sc["width_px"], sc["height_px"]

    def deg(p, q, d):  # vectorised: angle between rays (p*W, p*H, D) and (q*W, q*H, D)
        a = np.column_stack([p[:, 0] * w, p[:, 1] * h, d])
        b = np.column_stack([q[:, 0] * w, q[:, 1] * h, d])
        return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ij,ij->i", a, b)))

    def figs(p, q, d, reduce):
        if len(p) == 0:
            return {"cm": None, "deg": None, "px": None}
        e = p - q
        return {"cm": reduce(np.hypot(e[:, 0] * w, e[:, 1] * h)), "deg": reduce(deg(p, q, d)),
                "px": reduce(np.hypot(e[:, 0] * wp, e[:, 1] * hp))}

    def mean(a):
        return float(np.mean(a))

    def rms(a):
        return float(np.sqrt(np.mean(np.square(a))))

    points, n_all, n_ok = [], 0, 0
    for pt in case["points"]:
        ss = pt["samples"]
        ok = [s for s in ss if s["state"] == "ok" and s["x"] is not None and s["y"] is not None]
        p = np.array([[s["x"], s["y"]] for s in ok], dtype=float).reshape(-1, 2)
        d = np.array([s["distance_cm"] if s["distance_cm"] else case["default_distance_cm"] for s in ok], dtype=float)
        t = np.repeat(np.array([pt["target"]], dtype=float), len(p), axis=0)
        c = p.mean(axis=0) if len(p) else None
        points.append({
            "samples": len(ss), "valid": len(ok),
            "data_loss_pct": 100.0 * (len(ss) - len(ok)) / len(ss) if ss else 100.0,
            "accuracy": figs(p, t, d, mean),
            "precision": figs(p[1:], p[:-1], d[1:], rms),
            "precision_sd": figs(p, np.repeat(c[None], len(p), axis=0) if c is not None else p, d, rms),
        })
        n_all += len(ss)
        n_ok += len(ok)

    def over(k, u):
        v = [r[k][u] for r in points if r[k][u] is not None]
        return float(np.mean(v)) if v else None

    overall = {k: {u: over(k, u) for u in ("cm", "deg", "px")} for k in ("accuracy", "precision", "precision_sd")}
    overall.update(data_loss_pct=100.0 * (n_all - n_ok) / n_all if n_all else 100.0, samples=n_all, valid=n_ok)
    return {"points": points, "overall": overall}


def random_case(rng: np.random.Generator, name: str, n_points: int) -> dict:
    screen = {"width_cm": float(rng.uniform(25, 60)), "height_cm": float(rng.uniform(15, 35)),
              "width_px": int(rng.integers(1024, 2561)), "height_px": int(rng.integers(600, 1441))}
    targets = [[float(rng.uniform(-0.45, 0.45)), float(rng.uniform(-0.45, 0.45))] for _ in range(n_points)]
    points = []
    for i, tg in enumerate(targets):
        bias = rng.normal(0, 0.04, 2)
        samples = []
        n = 0 if i == 1 and n_points > 3 else int(rng.integers(1, 40))  # one empty target, some single-sample ones
        for k in range(n):
            state = STATES[int(rng.choice(4, p=[0.8, 0.08, 0.08, 0.04]))]
            xy = (np.array(tg) + bias + rng.normal(0, 0.01, 2)).tolist() if state == "ok" else [None, None]
            dist = None if rng.random() < 0.3 else float(rng.uniform(40, 90))
            samples.append({"t_ms": 1000.0 * i + 33.3 * k, "state": state, "x": xy[0], "y": xy[1], "distance_cm": dist})
        points.append({"target": tg, "samples": samples})
    return {"name": name, "screen": screen, "default_distance_cm": float(rng.uniform(50, 70)), "points": points}


def hand_case() -> dict:
    """Checkable by hand: a 40 x 30 cm screen, eye 50 cm away, two samples 0.1 right of the centre
    target (4 cm: atan(4/50) = 4.574 deg), one blink; a corner target with two samples."""
    ok = {"state": "ok", "distance_cm": 50.0}
    return {"name": "hand", "default_distance_cm": 50.0,
            "screen": {"width_cm": 40.0, "height_cm": 30.0, "width_px": 1600, "height_px": 1200},
            "points": [{"target": [0.0, 0.0], "samples": [
                {**ok, "t_ms": 0.0, "x": 0.1, "y": 0.0}, {**ok, "t_ms": 33.0, "x": 0.1, "y": 0.0},
                {"state": "blink", "x": None, "y": None, "distance_cm": None, "t_ms": 66.0}]},
                {"target": [0.4, 0.4], "samples": [
                {**ok, "t_ms": 1000.0, "x": 0.4, "y": 0.4}, {**ok, "t_ms": 1033.0, "x": 0.3, "y": 0.4}]}]}


def build() -> dict:
    rng = np.random.default_rng(20261215)
    cases = [hand_case()] + [random_case(rng, f"random-{i}", n) for i, n in enumerate([5, 9, 4, 13])]
    for c in cases:
        c["expected"] = expected(c)
    return {"about": "generated by tests/golden/make_metrics_vectors.py; do not edit. Definition: "
                     "webeyetrack/tracker/metrics.py", "cases": cases}


if __name__ == "__main__":
    OUT.write_text(json.dumps(build(), indent=1))
    print(OUT)
