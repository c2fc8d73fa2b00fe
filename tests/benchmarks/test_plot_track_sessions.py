"""benchmarks/plot_track_sessions.py draws a track_sessions.mjs report (a small report written here)."""

from __future__ import annotations

import json
import runpy
from pathlib import Path

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "plot_track_sessions.py"


def _report(path: Path) -> Path:
    sessions = [{"name": f"{i}-astronaut-v1{i}0-30fps-free12000", "models": {
        "/x/models_tfjs/blazegaze": {"calibration": 1.0 + i, "still": 1.5, "moved": 3.0},
        "/tmp/other": {"calibration": 1.1, "still": None, "moved": 2.0 + i}}} for i in range(3)]
    path.write_text(json.dumps({"models": ["/x/models_tfjs/blazegaze", "/tmp/other"], "sessions": sessions}))
    return path


def test_plot_reads_every_phase_and_writes_a_png(tmp_path):
    mod = runpy.run_path(str(SCRIPT))
    rep = _report(tmp_path / "r.json")
    names, models, data = mod["load"](rep)
    assert len(names) == 3 and models == ["/x/models_tfjs/blazegaze", "/tmp/other"]
    np.testing.assert_allclose(data["calibration"][:, 0], [1.0, 2.0, 3.0])
    assert np.isnan(data["still"][:, 1]).all()  # a missing figure stays missing, it is not drawn as 0
    assert mod["main"]([str(rep), "--label", "models_tfjs/blazegaze=shipped"]) == 0
    png = rep.with_suffix(".png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_plot_refuses_a_report_without_sessions(tmp_path):
    mod = runpy.run_path(str(SCRIPT))
    p = tmp_path / "empty.json"
    p.write_text(json.dumps({"models": [], "sessions": []}))
    with pytest.raises(SystemExit, match="no sessions"):
        mod["load"](p)
