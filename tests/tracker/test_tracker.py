"""Python Tracker and ``webeyetrack track`` with the test-fixture model (random weights, NOT a gaze
model) on a short video of a real face: states, personalisation by the card's procedure (checked
against the BlazeGaze parity fixture's Python weights), PRED.csv for every frame, clear errors."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from webeyetrack.cli import main
from webeyetrack.geometry.screen import Screen, screen_transform
from webeyetrack.tracker import ModelError, Tracker
from webeyetrack.tracker.gaze_model import GazeModel
from webeyetrack.tracker.io import TrackInputError, read_calib_csv

from .conftest import TEST_MODEL

PARITY = Path(__file__).resolve().parents[1] / "blazegaze" / "fixtures" / "parity" / "fixture.json"


@pytest.fixture(scope="module")
def model():
    return GazeModel(TEST_MODEL)


def test_adaptation_follows_the_card(model):
    """Same tiny architecture as the parity fixture: from its start weights, the card's SGD (lr
    0.05, 5 steps there) must end at the weights Python's HeadMAML computed."""
    fx = json.loads(PARITY.read_text())["adaptation"]
    start = [np.asarray(w, np.float32) for w in fx["start_weights"]]
    saved_card, saved_init = model.card, model.initial_head
    try:
        model.initial_head = start
        model.card = {**model.card, "adaptation": {**model.card["adaptation"], "learning_rate": fx["learning_rate"], "steps": fx["steps"]}}
        r = model.adapt(np.array(fx["embedding"]), np.array(fx["head_pose"]), np.array(fx["target"]))
        assert r.start_loss == pytest.approx(fx["start_loss"], abs=1e-4)
        assert r.final_loss == pytest.approx(fx["final_loss"], abs=1e-4)
        for got, want in zip(model.head.get_weights(), fx["final_weights"], strict=True):
            np.testing.assert_allclose(got, np.asarray(want), atol=1e-5)
    finally:
        model.card, model.initial_head = saved_card, saved_init
        model.reset_head()


def test_tracker_states_and_calibration(frames):
    tr = Tracker(model_dir=TEST_MODEL, calibration=None)
    assert tr.model.test_fixture
    out = [tr.process(f, i * 66.7).sample for i, f in enumerate(frames[:8])]
    assert {s.state for s in out} == {"uncalibrated"}
    assert all(s.x is None and s.head_pose is not None for s in out)
    assert 20 < out[-1].face_distance_cm < 200
    n = tr.add_calibration_point((0.2, -0.1), 0, 8 * 66.7)
    assert n > 0
    assert tr.last_adapt.final_loss < tr.last_adapt.start_loss
    s = tr.process(frames[8], 8 * 66.7).sample
    assert s.state == "ok" and s.x is not None and s.x_px is not None
    blank = np.full_like(frames[0], 128)
    assert tr.process(blank, 10 * 66.7).sample.state == "noFace"
    with pytest.raises(ValueError, match="RGB uint8"):
        tr.process(frames[0].astype(np.float32), 0)
    tr.reset_calibration()
    assert tr.process(frames[9], 11 * 66.7).sample.state == "uncalibrated"
    tr.close()


def test_tracker_answers_on_the_participants_screen(frames):
    # the model answers on its card's output_screen; on a 24" monitor the tracker must give the same
    # physical point (calibration targets go the other way, so both heads adapt identically)
    user = Screen(52.7, 29.6, 2560, 1440, 2.5)
    a, b = Tracker(model_dir=TEST_MODEL, calibration=None), Tracker(model_dir=TEST_MODEL, screen=user, calibration=None)
    tr = screen_transform(a.model.screen, user)
    assert not tr.identity
    for i, f in enumerate(frames[:6]):
        a.process(f, i * 66.7)
        b.process(f, i * 66.7)
    target = np.array([0.3, -0.2])
    a.add_calibration_point(target, 0, 6 * 66.7)
    b.add_calibration_point(tr.apply(target), 0, 6 * 66.7)
    for wa, wb in zip(a.model.head.get_weights(), b.model.head.get_weights(), strict=True):
        np.testing.assert_allclose(wa, wb, atol=1e-6)
    sa, sb = a.process(frames[6], 6 * 66.7).sample, b.process(frames[6], 6 * 66.7).sample
    np.testing.assert_allclose(tr.apply([sa.x, sa.y]), [sb.x, sb.y], atol=1e-5)
    a.close()
    b.close()


def test_tracker_without_model_never_outputs_gaze(frames):
    tr = Tracker(model_dir=None)
    assert tr.process(frames[0], 0).sample.state == "uncalibrated"
    with pytest.raises(ModelError, match="no gaze model"):
        tr.add_calibration_point((0, 0), 0, 10)
    tr.close()


def test_track_cli_writes_every_frame(tmp_path, face_video, frames, capsys):
    calib = tmp_path / "calib.csv"
    calib.write_text("t_start_ms,t_end_ms,x,y\n130,400,-0.3,-0.2\n400,740,0.3,0.2\n")  # the first frames: scale settling
    out = tmp_path / "pred.csv"
    assert main(["track", str(face_video), "--calib", str(calib), "--out", str(out), "--model", str(TEST_MODEL),
                 "--screen-cm", "30", "17", "--focal-px", "500"]) == 0
    text = capsys.readouterr().out
    assert "test fixture" in text and "calibration: 2 of 2 points usable" in text
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == len(frames)
    assert list(rows[0].keys()) == ["t_ms", "x", "y", "state"]
    assert [float(r["t_ms"]) for r in rows[:3]] == pytest.approx([0, 1000 / 15, 2000 / 15], abs=1e-3)
    assert all(r["state"] == "ok" and r["x"] != "" for r in rows)


def test_track_cli_errors(tmp_path, face_video, capsys):
    good = tmp_path / "calib.csv"
    good.write_text("t_start_ms,t_end_ms,x,y\n0,300,0,0\n")
    out = tmp_path / "p.csv"
    assert main(["track", str(face_video), "--calib", str(good), "--out", str(out), "--model", str(tmp_path / "nomodel")]) == 2
    assert "model_card.json is missing" in capsys.readouterr().err
    bad = tmp_path / "bad.csv"
    for body, msg in [("a,b,c,d\n1,2,3,4\n", "header must be"), ("t_start_ms,t_end_ms,x,y\n0,x,0,0\n", "must be a number"),
                      ("t_start_ms,t_end_ms,x,y\n10,0,0,0\n", "t_end_ms < t_start_ms"),
                      ("t_start_ms,t_end_ms,x,y\n0,10,0.9,0\n", "normalised"), ("t_start_ms,t_end_ms,x,y\n", "no calibration rows")]:
        bad.write_text(body)
        with pytest.raises(TrackInputError, match=msg):
            read_calib_csv(bad)
    assert main(["track", str(face_video), "--calib", str(bad), "--out", str(out), "--model", str(TEST_MODEL)]) == 2
    junk = tmp_path / "junk.webm"
    junk.write_bytes(b"not a video at all" * 10)
    assert main(["track", str(junk), "--calib", str(good), "--out", str(out), "--model", str(TEST_MODEL)]) == 2
    assert "cannot decode" in capsys.readouterr().err
