"""Python tracker pipeline: hand-computed values (the same as the JS unit tests) and the shared
parity vectors still matching the Python code."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from webeyetrack.geometry.screen import Screen
from webeyetrack.tracker.calibration import (
    CalibrationCollector,
    CalibrationOptions,
    FrameRecord,
    evenly_spaced,
)
from webeyetrack.tracker.fixation import FixationDetector, FixationOptions, angular_velocity_deg_s
from webeyetrack.tracker.metrics import validation_metrics
from webeyetrack.tracker.one_euro import OneEuroFilter, OneEuroOptions, smoothing_alpha
from webeyetrack.tracker.sample import make_gaze_sample

VECTORS = Path(__file__).resolve().parent / "vectors" / "pipeline.json"
SCREEN = Screen(34, 19, 1920, 1080)


def test_one_euro_hand_values():
    assert smoothing_alpha(1, 0.1) == pytest.approx(0.3858695, abs=1e-6)
    f = OneEuroFilter(OneEuroOptions(min_cutoff_hz=1, beta=0))
    assert f.filter(0, [0, 2]) == [0, 2]
    assert f.filter(100, [1, 2])[0] == pytest.approx(0.3858695, abs=1e-6)
    assert f.filter(400, [5]) == [5]  # length change restarts
    g = OneEuroFilter(OneEuroOptions(min_cutoff_hz=1, beta=1))
    g.filter(0, [0])
    assert g.filter(100, [1])[0] == pytest.approx(0.753257, abs=1e-5)
    assert g.filter(400, [7]) == [7]  # gap of 300 ms > 250 ms
    with pytest.raises(ValueError, match="min_cutoff_hz"):
        OneEuroOptions(min_cutoff_hz=0)


def test_ivt_hand_values():
    dx = math.tan(math.radians(0.6)) * 60 / 34
    assert angular_velocity_deg_s((0, 0), (dx, 0), 20, 60, SCREEN) == pytest.approx(30)
    d = FixationDetector(FixationOptions(), SCREEN)
    ids = [d.push(t, x, 0.0, 60)[0] for t, x in [(0, 0), (20, 0.018), (40, 0.018), (60, 0.018)]]
    assert ids == [None, None, None, 1]
    fid, ev = d.push(80, 0.037, 0.0, 60)
    assert fid is None and [(e.type, e.id, e.t, e.duration_ms) for e in ev] == [("end", 1, 60, 60)]


def test_sample_and_metrics():
    s = make_gaze_sample(5, "ok", SCREEN, 0.25, -0.5, fixation_id=3, confidence=2)
    assert (s.x_px, s.y_px, s.confidence) == (1440, 0, 1)
    b = make_gaze_sample(5, "blink", SCREEN, 0.25, 0.1, fixation_id=3, confidence=0.9)
    assert (b.x, b.y, b.x_px, b.fixation_id, b.confidence) == (None, None, None, None, 0)
    with pytest.raises(ValueError, match="unknown gaze state"):
        make_gaze_sample(0, "gazing", SCREEN)

    def ok(x, y):
        return make_gaze_sample(0, "ok", SCREEN, x, y, face_distance_cm=60)

    r = validation_metrics([((0, 0), [ok(0.1, 0), ok(0.1, 0), make_gaze_sample(0, "blink", SCREEN)]),
                            ((0, 0), [ok(0, 0), ok(0.1, 0), ok(0, 0)])], SCREEN)
    a, b2 = r["points"]
    assert a["data_loss_pct"] == pytest.approx(100 / 3)
    assert a["accuracy"]["cm"] == pytest.approx(3.4)
    assert a["accuracy"]["deg"] == pytest.approx(3.24329, abs=1e-5)
    assert b2["precision"]["px"] == pytest.approx(192)
    assert r["overall"]["data_loss_pct"] == pytest.approx(100 / 6)


def test_calibration_collection():
    c = CalibrationCollector(CalibrationOptions(max_samples_per_point=100))
    for t in range(0, 1001, 100):
        c.add_frame(FrameRecord(t, t != 500, (0.0, 0.0, 60.0), (0.0, 0.0, 0.0)))
    assert [f.t for f in c.samples_in(0, 1000)] == [100, 200, 300, 400, 700, 800, 900, 1000]
    assert evenly_spaced([1, 2, 3, 4, 5, 6], 3) == [2, 4, 6]
    k = CalibrationCollector(CalibrationOptions(click_window_ms=250, click_ttl_ms=1000, click_cap=2))
    for t in range(0, 3001, 100):
        k.add_frame(FrameRecord(t, True, (0.0, 0.0, 60.0), (0.0, 0.0, 0.0)))
        if t in (1000, 1500, 2000):
            k.add_click((t / 10000, 0), t)
    assert [p.t for p in k.clicks] == [1500, 2000]
    assert [p.t for p in k.active_points(2600)] == [2000]
    # the frame buffer is bounded by count too (a huge buffer_ms, or a clock that does not advance)
    b = CalibrationCollector(CalibrationOptions(buffer_ms=1e9, max_buffer_frames=5))
    for t in range(0, 1001, 100):
        b.add_frame(FrameRecord(t, True, (0.0, 0.0, 60.0), (0.0, 0.0, 0.0)))
    assert [f.t for f in b.frames] == [600, 700, 800, 900, 1000]
    d = CalibrationCollector()
    for _ in range(3100):
        d.add_frame(FrameRecord(0, True, (0.0, 0.0, 60.0), (0.0, 0.0, 0.0)))
    assert len(d.frames) == 3000
    # window points are bounded too: a session that adds drift-check points without resetting
    w = CalibrationCollector(CalibrationOptions(max_points=3))
    for t in range(0, 1001, 100):
        w.add_frame(FrameRecord(t, True, (0.0, 0.0, 60.0), (0.0, 0.0, 0.0)))
    for i in range(5):
        w.add_calibration_point((i / 10, 0), 0, 1000)
    assert [p.target[0] for p in w.points] == [0.2, 0.3, 0.4]
    assert CalibrationOptions().max_points == 64


def test_shared_vectors_match_python():
    """tests/tracker/vectors/pipeline.json (read by the JS parity test) is what this code computes."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("mkvec", Path(__file__).with_name("make_pipeline_vectors.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    fresh = json.loads(json.dumps(mod.build()))
    stored = json.loads(VECTORS.read_text())
    assert fresh["frames"] == stored["frames"]
    exp_f, exp_s = fresh["expected"], stored["expected"]
    assert [s["state"] for s in exp_f["samples"]] == [s["state"] for s in exp_s["samples"]]
    for a, b in zip(exp_f["samples"], exp_s["samples"], strict=True):
        for k in ("x", "y", "confidence", "face_distance_cm"):
            assert (a[k] is None and b[k] is None) or a[k] == pytest.approx(b[k], rel=1e-12, abs=1e-12)
    assert [(e["type"], e["id"], e["samples"]) for e in exp_f["events"]] == [(e["type"], e["id"], e["samples"]) for e in exp_s["events"]]
    assert exp_f["still"] == exp_s["still"] and exp_f["picks"] == exp_s["picks"]


def test_calibration_keeps_only_the_fixation():
    from webeyetrack.tracker.calibration import binocular_iris, on_fixation

    c = CalibrationCollector(CalibrationOptions(max_samples_per_point=100))
    for t in range(0, 1001, 100):
        iris = (0.1, 0.0) if t <= 300 else (-0.02 + (0.01 if t % 200 else -0.01), 0.005)
        c.add_frame(FrameRecord(t, True, (0.0, 0.0, 60.0), (0.0, 0.0, 0.0), iris=iris))
    assert [f.t for f in c.samples_in(100, 1000)] == [400, 500, 600, 700, 800, 900, 1000]
    two = [FrameRecord(0, True, None, None, iris=(0, 0)), FrameRecord(1, True, None, None, iris=(1, 1))]
    assert len(on_fixation(two, 0.06)) == 2
    assert binocular_iris([0.1, 0.2, 0.3, 0.0, 0.3, 0.3]) == pytest.approx((0.2, 0.1))
    assert binocular_iris(None) is None
