"""The participant page end to end in headless Chromium (pilot mode: the mouse is the gaze source,
because the tracker library does not exist yet): consent, checks, calibration, validation, one
image stimulus, upload through the IndexedDB queue, thank-you; then the researcher's report and
export contain the session. Also runs the upload-queue unit tests (node --test)."""

from __future__ import annotations

import io
import json
import shutil
import subprocess
from pathlib import Path

import httpx
import pytest
from PIL import Image
from webeyetrack.server.loadsim import prepare_server

from webeyetrack import paths

JS_DIR = Path(__file__).parent / "js"
NODE = shutil.which("node")


@pytest.mark.skipif(NODE is None, reason="node not installed")
def test_upload_queue_and_screen_size_unit_tests():
    r = subprocess.run([NODE, "--test", str(JS_DIR / "upload_queue.test.mjs"), str(JS_DIR / "screen_size.test.mjs"),
                        str(JS_DIR / "gaze_source.test.mjs")], capture_output=True, text=True,
                       timeout=60, cwd=paths.REPO_ROOT)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]


@pytest.mark.skipif(NODE is None or not Path("/usr/bin/chromium").exists()
                    or not (paths.NODE_MODULES / "playwright-core").exists(),
                    reason="needs node, /usr/bin/chromium and npm playwright-core")
def test_participant_flow_in_browser(tmp_path):
    server, token, _ = prepare_server(tmp_path)
    server.start()
    try:
        h = {"Authorization": f"Bearer {token}"}
        with httpx.Client(base_url=server.url, headers=h, timeout=30) as c:
            study = c.post("/api/studies", json={
                "name": "Browser pilot", "consent_text": "Consent for the pilot.",
                "screen": {"require_fullscreen": False},
                "calibration": {"n_calibration_points": 5, "n_validation_points": 4, "point_duration_ms": 400},
                "recruitment": {"url_params": ["PROLIFIC_PID", "STUDY_ID"],
                                "completion_url": f"{server.url}/api/health?done={{PROLIFIC_PID}}"},
            }).raise_for_status().json()
            buf = io.BytesIO()
            Image.new("RGB", (64, 48), "blue").save(buf, "PNG")
            c.post(f"/api/studies/{study['id']}/stimuli/upload", files={"image": ("b.png", buf.getvalue(), "image/png")},
                   data={"name": "blue", "duration_ms": "800"}).raise_for_status()
            link = c.post(f"/api/studies/{study['id']}/links", json={}).raise_for_status().json()[0]
            # a panel's parameters on the link: the recorded ones are kept, anything else is dropped
            url = link["url"].replace("/study/#", "/study/?source=pointer&PROLIFIC_PID=p%20id%2F7&STUDY_ID=s1"
                                      "&email=someone%40example.org#")
            offset_px = 20
            card_px = 400  # the participant matched a bank card (8.56 cm) with a 400 px outline
            px_per_cm = card_px / 8.56
            r = subprocess.run([NODE, str(JS_DIR / "participant_flow.mjs"), url, str(offset_px), str(card_px)], capture_output=True,
                               text=True, timeout=90, cwd=paths.REPO_ROOT)
            assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
            out = json.loads(r.stdout.strip().splitlines()[-1])
            assert out["done"] and out["blocked"] == [] and out["errors"] == [], out
            assert out["landed"] == f"{server.url}/api/health?done=p%20id%2F7", out

            (sess,) = c.get(f"/api/studies/{study['id']}/sessions").json()
            assert sess["status"] == "completed" and sess["gaze_source"] == "pointer-pilot"
            assert sess["url_params"] == {"PROLIFIC_PID": "p id/7", "STUDY_ID": "s1"}
            assert sess["n_samples"] > 50 and sess["screen"]["width_px"] == 1280
            assert sess["screen"]["width_cm"] == pytest.approx(1280 / px_per_cm, rel=1e-6)
            assert sess["screen"]["height_cm"] == pytest.approx(720 / px_per_cm, rel=1e-6)
            rep = c.get(f"/api/sessions/{sess['id']}/report").json()
            v = rep["validation"]
            assert len(v["points"]) == 4 and not v["screen_size_assumed"]
            # the pointer sat offset_px right of every target: 20 CSS px = 0.428 cm at the matched
            # 46.7 px/cm (0.529 cm had the report assumed 96 px/inch); the median over points, since
            # on a busy machine the pointer may still travel in a few samples
            per_point = sorted(p["accuracy_cm"] for p in v["points"])
            assert (per_point[1] + per_point[2]) / 2 == pytest.approx(offset_px / px_per_cm, abs=0.05), per_point
            assert rep["n_markers"] >= 6 and any(k.startswith("heatmap_") for k in rep["plots"])
            csv = c.get(f"/api/sessions/{sess['id']}/export/csv").text
            assert len(csv.strip().splitlines()) == sess["n_samples"] + 1
    finally:
        server.stop()
