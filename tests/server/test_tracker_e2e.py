"""The participant page with the real tracker library (web/dist/webeyetrack.js) on Chromium's fake
webcam (a short session rendered by the synthetic engine): consent -> camera -> calibration (addCalibrationSample) -> validation -> stimulus -> upload
-> thank-you, then the researcher's report and export contain the session.

The gaze model is the tracker's TEST FIXTURE (random weights), so only the chain is checked, not
accuracy. It takes about a minute in headless Chromium (face_mesh on SwiftShader runs at a few
frames per second), so a plain local pytest run skips it; scripts/test.sh (and so CI) sets
WEBEYETRACK_E2E_TRACKER=1 and runs it:

    WEBEYETRACK_E2E_TRACKER=1 .venv/bin/python -m pytest tests/server/test_tracker_e2e.py -q
"""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
from pathlib import Path

import httpx
import pytest
from PIL import Image
from webeyetrack.server.loadsim import prepare_server

from webeyetrack import paths

JS = Path(__file__).parent / "js" / "participant_tracker_e2e.mjs"
NEEDS = [paths.WEB_DIST / "webeyetrack.js", paths.REPO_ROOT / "tests" / "tracker" / "fixtures" / "test_model",
         Path("/usr/bin/chromium"), paths.NODE_MODULES / "playwright-core"]

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(os.environ.get("WEBEYETRACK_E2E_TRACKER") != "1",
                       reason="about 60 s: set WEBEYETRACK_E2E_TRACKER=1 to run"),
]


def test_participant_session_with_the_tracker(tmp_path):
    missing = [str(p) for p in NEEDS if not p.exists()]
    assert not missing and shutil.which("node"), f"missing: {missing} (build with `node web/build.mjs`)"
    # A short synthetic session from the engine (a rendered face looking at calibration dots),
    # played to Chromium as its webcam.
    script = tmp_path / "script.yaml"
    script.write_text("seed: 5\nsubject: astronaut-v004\nfps: 15\nhead: {distance_cm: 60}\n"
                      "phases:\n  - {type: calibration, grid: 2, dot_ms: 1000}\n")
    subprocess.run([str(paths.REPO_ROOT / ".venv" / "bin" / "webeyetrack"), "synth", "session", "--script", str(script),
                    "--out", str(tmp_path / "session"), "--no-webm"], check=True, capture_output=True)
    clip = tmp_path / "session" / "session.y4m"
    server, token, _ = prepare_server(tmp_path / "data")
    server.start()
    try:
        with httpx.Client(base_url=server.url, headers={"Authorization": f"Bearer {token}"}, timeout=60) as c:
            study = c.post("/api/studies", json={
                "name": "tracker e2e", "consent_text": "ok",
                "screen": {"require_fullscreen": False, "min_width_px": 800, "min_height_px": 600},
                "calibration": {"n_calibration_points": 5, "n_validation_points": 4, "point_duration_ms": 1500},
            }).raise_for_status().json()
            buf = io.BytesIO()
            Image.new("RGB", (64, 48), "blue").save(buf, "PNG")
            c.post(f"/api/studies/{study['id']}/stimuli/upload", files={"image": ("b.png", buf.getvalue(), "image/png")},
                   data={"name": "blue", "duration_ms": "1500"}).raise_for_status()
            link = c.post(f"/api/studies/{study['id']}/links", json={}).raise_for_status().json()[0]
            url = link["url"].replace("/study/#", "/study/?model=/__test_model__/#")
            r = subprocess.run(["node", str(JS), url, str(clip)], capture_output=True, text=True, timeout=300,
                               cwd=paths.REPO_ROOT)
            out = json.loads(r.stdout.strip().splitlines()[-1])
            assert r.returncode == 0 and out["done"], r.stdout[-2000:] + r.stderr[-2000:]
            assert out["blocked"] == [] and out["errors"] == [], out
            (sess,) = c.get(f"/api/studies/{study['id']}/sessions").json()
            assert sess["status"] == "completed" and sess["gaze_source"].startswith("webeyetrack")
            assert sess["n_samples"] > 20 and sess["n_markers"] >= 8
            rep = c.get(f"/api/sessions/{sess['id']}/report").json()
            assert rep["n_samples"] == sess["n_samples"] and len(rep["validation"]["points"]) == 4
            assert 10 < rep["validation"]["viewing_distance_cm"] <= 300  # measured by the tracker
            assert rep["validation"]["screen_size_assumed"]  # the participant had no card at hand
            csv = c.get(f"/api/sessions/{sess['id']}/export/csv").text
            assert len(csv.strip().splitlines()) == sess["n_samples"] + 1
            # the tracker's own states, and head pose + distance uploaded with every measured face
            import pandas as pd

            smp = pd.read_csv(io.StringIO(csv))
            assert set(smp["state"]) <= {"ok", "blink", "noFace", "uncalibrated"} and "ok" in set(smp["state"])
            ok = smp[smp["state"] == "ok"]
            assert ok[["head_yaw_deg", "head_z_cm", "distance_cm"]].notna().all().all(), ok.head()
            assert ((ok["head_z_cm"] > 20) & (ok["head_z_cm"] < 150)).all()
            for url in rep["plots"].values():
                assert c.get(url).content[:4] == b"\x89PNG"
    finally:
        server.stop()
