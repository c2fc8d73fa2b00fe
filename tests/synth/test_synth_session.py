"""`webeyetrack synth session`: video files and the per-frame truth agree with the script."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from webeyetrack.training.synth.session import SessionScriptError, load_script, render_session

from webeyetrack.cli import main

SCRIPT = """
fps: 10
width: 160
height: 120
hfov_deg: 40
degradation: 0.0
blink_rate_hz: 0
head: {distance_cm: 45}
phases:
  - {type: calibration, grid: 2, dot_ms: 500}
  - {type: free, duration_ms: 600}
  - {type: validation, points: 1, dot_ms: 500}
"""


def test_session_writes_videos_and_truth(tmp_path):
    script = tmp_path / "s.yaml"
    script.write_text(SCRIPT)
    out = tmp_path / "out"
    summary = render_session(script, out, progress=False)
    n = summary["frames"]
    assert n == int((4 * 500 + 600 + 500) * 10 / 1000)
    with (out / "truth.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == n
    assert [r["phase"] for r in rows[:20]] == ["calibration"] * 20
    assert {r["phase"] for r in rows} == {"calibration", "free", "validation"}
    # Calibration dots form a 2x2 grid; once the eyes arrive (saccade = 0) they look at the dot.
    dots = {(r["dot_x"], r["dot_y"]) for r in rows if r["phase"] == "calibration"}
    assert len(dots) == 4
    settled = [r for r in rows if r["phase"] == "calibration" and r["saccade"] == "0"]
    assert settled
    for r in settled:
        assert abs(float(r["target_x"]) - float(r["dot_x"])) < 0.02
        assert abs(float(r["target_y"]) - float(r["dot_y"])) < 0.02
    assert all(math.isnan(float(r["dot_x"])) for r in rows if r["phase"] == "free")
    # Y4M: header + n frames of I420.
    data = (out / "session.y4m").read_bytes()
    header = data.split(b"\n", 1)[0].decode()
    assert header.startswith("YUV4MPEG2 W160 H120 F10:1") and "C420" in header
    assert data.count(b"FRAME") >= n
    frame_bytes = 6 + 160 * 120 * 3 // 2
    assert len(data) == len(header) + 1 + n * frame_bytes
    assert (out / "session.webm").stat().st_size > 1000
    assert np.isfinite([float(r["head_tz_cm"]) for r in rows]).all()


def test_bad_script_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("phases:\n  - {type: dance}\n")
    with pytest.raises(SessionScriptError, match="type"):
        load_script(bad)
    assert main(["synth", "session", "--script", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "phase 0" in capsys.readouterr().err
    typo = tmp_path / "typo.yaml"
    typo.write_text("fsp: 30\n")
    with pytest.raises(SessionScriptError, match="unknown keys"):
        load_script(typo)


def test_head_offset_glides_to_each_phase_and_stays(tmp_path):
    from webeyetrack.training.synth.session import head_offset_at

    spans = [
        ("calibration", 0, 0.0, 1000.0, {}),
        ("free", 1, 1000.0, 3000.0, {"head_offset": {"x_cm": 4.0, "distance_cm": -10.0}, "head_offset_ms": 1000}),
        ("validation", 2, 3000.0, 4000.0, {"head_offset": {"x_cm": 4.0, "distance_cm": -10.0}}),
    ]
    np.testing.assert_allclose(head_offset_at(spans, 500.0), 0.0)
    np.testing.assert_allclose(head_offset_at(spans, 1500.0)[[0, 2]], [2.0, -5.0])  # half way
    np.testing.assert_allclose(head_offset_at(spans, 2500.0)[[0, 2]], [4.0, -10.0])
    np.testing.assert_allclose(head_offset_at(spans, 3500.0)[[0, 2]], [4.0, -10.0])  # same offset: no glide
    np.testing.assert_allclose(head_offset_at(spans, 4000.0)[[0, 2]], [4.0, -10.0])  # the last frame
    # and the rendered truth follows it
    script = tmp_path / "s.yaml"
    script.write_text(SCRIPT.replace("{type: validation, points: 1, dot_ms: 500}",
                                     "{type: validation, points: 1, dot_ms: 500, head_offset: {x_cm: 5}, "
                                     "head_offset_ms: 0}").replace("head: {distance_cm: 45}",
                                                                    "head: {distance_cm: 45, sway_cm: 0}"))
    render_session(script, tmp_path / "o", progress=False, webm=False)
    with (tmp_path / "o" / "truth.csv").open() as f:
        rows = list(csv.DictReader(f))
    cal = np.mean([float(r["head_tx_cm"]) for r in rows if r["phase"] == "calibration"])
    val = np.mean([float(r["head_tx_cm"]) for r in rows if r["phase"] == "validation"])
    assert val - cal == pytest.approx(5.0, abs=0.05)
    bad = tmp_path / "bad.yaml"
    bad.write_text("phases:\n  - {type: free, head_offset: {roll_deg: 3}}\n")
    with pytest.raises(SessionScriptError, match="head_offset"):
        load_script(bad)


def test_dot_phase_with_explicit_targets(tmp_path):
    from webeyetrack.training.synth.session import plan_fixations

    script = load_script(None)
    script["phases"] = [{"type": "validation", "targets": [[0, 0], [0.25, -0.25]], "dot_ms": 500}]
    fix, total, _ = plan_fixations(script, np.random.default_rng(0))
    assert [f.target.tolist() for f in fix] == [[0, 0], [0.25, -0.25]] and total == 1000
    script["phases"] = [{"type": "validation", "targets": [[0.7, 0]]}]
    with pytest.raises(SessionScriptError, match="targets"):
        plan_fixations(script, np.random.default_rng(0))


def test_reuse_keeps_a_session_of_the_same_script_and_renderer_only(tmp_path):
    import json

    from webeyetrack.training.synth.render import RENDER_VERSION

    script = tmp_path / "s.yaml"
    script.write_text(SCRIPT)
    out = tmp_path / "out"
    first = render_session(script, out, webm=False, progress=False)
    assert first["render_version"] == RENDER_VERSION
    stamp = (out / "truth.csv").stat().st_mtime_ns
    assert render_session(script, out, webm=False, progress=False, reuse=True)["render_seconds"] == first["render_seconds"]
    assert (out / "truth.csv").stat().st_mtime_ns == stamp  # kept
    # another seed is another script: rendered again
    assert render_session(script, out, seed=99, webm=False, progress=False, reuse=True)["script"]["seed"] == 99
    # a session from an older renderer is rendered again
    meta = json.loads((out / "session.json").read_text())
    (out / "session.json").write_text(json.dumps({**meta, "render_version": RENDER_VERSION - 1}))
    stamp = (out / "truth.csv").stat().st_mtime_ns
    again = render_session(script, out, seed=99, webm=False, progress=False, reuse=True)
    assert again["render_version"] == RENDER_VERSION and (out / "truth.csv").stat().st_mtime_ns != stamp
    # a missing file too (asking for the WebM that was never written)
    assert render_session(script, out, seed=99, progress=False, reuse=True)["files"]["webm"] == "session.webm"


def test_two_renders_of_a_script_decode_to_the_same_frames(tmp_path):
    """The WebM is encoded deterministically, so benchmarks on re-rendered sessions do not move."""
    import hashlib

    from webeyetrack.tracker.io import read_video

    script = tmp_path / "s.yaml"
    script.write_text(SCRIPT)
    digests = []
    for k in range(2):
        render_session(script, tmp_path / f"r{k}", progress=False)
        _, frames = read_video(tmp_path / f"r{k}" / "session.webm")
        h = hashlib.sha256()
        for _, _, rgb in frames:
            h.update(rgb.tobytes())
        digests.append(h.hexdigest())
    assert digests[0] == digests[1]
