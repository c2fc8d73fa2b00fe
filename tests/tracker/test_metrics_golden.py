"""The one validation metric, pinned by tests/golden/metrics_vectors.json: the tracker's
``validation_metrics`` and the study server's report give the golden figures (computed by an
independent numpy implementation in tests/golden/make_metrics_vectors.py). The browser tracker's
``validationMetrics`` is held to the same file by web/test/unit/metrics_golden.test.js."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from types import SimpleNamespace

import pytest
from webeyetrack.server.quality import validation_summary

from webeyetrack.tracker.metrics import validation_metrics

GOLDEN = Path(__file__).resolve().parents[1] / "golden" / "metrics_vectors.json"
CASES = json.loads(GOLDEN.read_text())["cases"]
KEYS = ("accuracy", "precision", "precision_sd")


def near(a, b, what):
    if b is None:
        assert a is None, what
    else:
        assert a == pytest.approx(b, rel=1e-9, abs=1e-12), what


def same_up_to_rounding(a, b, path="cases") -> None:
    """Equal structure, strings, ints and None; floats equal to a few ulps. numpy's arccos and
    arctan2 take CPU-specific SIMD paths, so the last bit of a degree figure differs between
    machines (seen: 0.5276144272361352 vs ...353); the generator is still what wrote the file."""
    assert type(a) is type(b), f"{path}: {type(a).__name__} vs {type(b).__name__}"
    if isinstance(a, dict):
        assert a.keys() == b.keys(), f"{path}: keys {sorted(a)} vs {sorted(b)}"
        for k in a:
            same_up_to_rounding(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), f"{path}: length {len(a)} vs {len(b)}"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            same_up_to_rounding(x, y, f"{path}[{i}]")
    elif isinstance(a, float):
        assert a == pytest.approx(b, rel=1e-13, abs=1e-15), f"{path}: {a!r} vs {b!r}"
    else:
        assert a == b, f"{path}: {a!r} vs {b!r}"


def test_golden_file_is_what_the_generator_writes():
    spec = importlib.util.spec_from_file_location("mkmet", GOLDEN.with_name("make_metrics_vectors.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    same_up_to_rounding(mod.build()["cases"], CASES)


def test_the_rounding_check_still_catches_a_changed_figure():
    changed = json.loads(json.dumps(CASES))
    changed[1]["expected"]["overall"]["accuracy"]["deg"] *= 1 + 1e-9
    with pytest.raises(AssertionError, match="accuracy.deg"):
        same_up_to_rounding(changed, CASES)


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_tracker_metric_matches_golden(case):
    r = validation_metrics([(p["target"], p["samples"]) for p in case["points"]], SimpleNamespace(**case["screen"]),
                           default_distance_cm=case["default_distance_cm"])
    exp = case["expected"]
    for i, (got, want) in enumerate(zip(r["points"], exp["points"], strict=True)):
        assert (got["samples"], got["valid"]) == (want["samples"], want["valid"])
        near(got["data_loss_pct"], want["data_loss_pct"], f"point {i} data loss")
        for k in KEYS:
            for u in ("cm", "deg", "px"):
                near(got[k][u], want[k][u], f"point {i} {k}.{u}")
    for k in KEYS:
        for u in ("cm", "deg", "px"):
            near(r["overall"][k][u], exp["overall"][k][u], f"overall {k}.{u}")
    near(r["overall"]["data_loss_pct"], exp["overall"]["data_loss_pct"], "overall data loss")


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_server_report_matches_golden(case):
    """The same samples uploaded as a validation result give the same figures in the report."""
    sc = case["screen"]
    screen = {"width_px": sc["width_px"], "height_px": sc["height_px"], "width_cm": sc["width_cm"],
              "height_cm": sc["height_cm"]}
    val = {"viewing_distance_cm": case["default_distance_cm"],
           "points": [{"target_x": p["target"][0], "target_y": p["target"][1], "samples": p["samples"]}
                      for p in case["points"]]}
    s = validation_summary(val, screen, 60.0)
    o = case["expected"]["overall"]
    near(s.accuracy_deg, o["accuracy"]["deg"], "accuracy deg")
    near(s.accuracy_cm, o["accuracy"]["cm"], "accuracy cm")
    near(s.precision_rms_s2s_deg, o["precision"]["deg"], "rms-s2s deg")
    near(s.precision_rms_s2s_cm, o["precision"]["cm"], "rms-s2s cm")
    near(s.precision_sd_deg, o["precision_sd"]["deg"], "sd deg")
    near(s.precision_sd_cm, o["precision_sd"]["cm"], "sd cm")
    near(s.data_loss_pct, o["data_loss_pct"], "data loss")
    for p, want in zip(s.points, case["expected"]["points"], strict=True):
        near(p.accuracy_deg, want["accuracy"]["deg"], "point accuracy")
        near(p.precision_sd_deg, want["precision_sd"]["deg"], "point sd")
