"""The researcher page (study dashboard) in headless Chromium against a live server: the sessions
table shows the API's quality figures and exclusion flags, refreshes by itself, edits settings,
revokes a link, deletes a withdrawn session (audited) and shows pooled heatmaps; a screenshot is
saved (docs/study/dashboard.png when WEBEYETRACK_DOCS_SCREENSHOT=1)."""

from __future__ import annotations

import io
import json
import os
import shutil
import subprocess
from pathlib import Path

import httpx
import numpy as np
import pytest
from PIL import Image
from webeyetrack.server.loadsim import prepare_server

from webeyetrack import paths

JS = Path(__file__).parent / "js" / "researcher_dashboard.mjs"
NODE = shutil.which("node")


def _session(c: httpx.Client, link: str, pid: str, *, offset: float, loss_every: int, stim: int, rng) -> None:
    s = c.post("/api/participant/sessions", json={
        "link_token": link, "consent": True, "screen": {"width_px": 1280, "height_px": 720, "width_cm": 34.0,
                                                         "height_cm": 19.1},
        "gaze_source": "pointer-pilot", "url_params": {"PROLIFIC_PID": pid}}).raise_for_status().json()
    h = {"Authorization": f"Bearer {s['session_token']}"}
    val = {"points": [{"target_x": x, "target_y": y, "samples": [
        {"t_ms": 20.0 * i, "x": x + offset + float(rng.normal(0, 0.004)), "y": y + float(rng.normal(0, 0.004)),
         "state": "ok"} for i in range(25)]} for x, y in ((0, 0), (-0.4, -0.4), (0.4, -0.4), (-0.4, 0.4), (0.4, 0.4))]}
    c.post("/api/participant/session/validation", json=val, headers=h).raise_for_status()
    centre = rng.normal([0.05, -0.05], 0.08, size=(600, 2))
    samples = [{"t_ms": 1000 + 33.3 * i, "x": float(np.clip(centre[i, 0], -0.5, 0.5)),
                "y": float(np.clip(centre[i, 1], -0.5, 0.5)), "state": "ok"} for i in range(600)]
    for i, smp in enumerate(samples):
        if loss_every and i % loss_every == 0:
            smp.update(state="noFace", x=None, y=None)
    markers = [{"t_ms": 1000.0, "kind": "stimulus_onset", "stimulus_id": stim},
               {"t_ms": 21000.0, "kind": "stimulus_offset", "stimulus_id": stim}]
    c.post("/api/participant/session/batches", json={"seq": 0, "samples": samples, "markers": markers},
           headers=h).raise_for_status()
    c.post("/api/participant/session/finish", json={"status": "completed"}, headers=h).raise_for_status()


@pytest.mark.skipif(NODE is None or not Path("/usr/bin/chromium").exists()
                    or not (paths.NODE_MODULES / "playwright-core").exists(),
                    reason="needs node, /usr/bin/chromium and npm playwright-core")
def test_dashboard_in_browser(tmp_path):
    server, token, _ = prepare_server(tmp_path)
    server.start()
    rng = np.random.default_rng(7)
    try:
        with httpx.Client(base_url=server.url, headers={"Authorization": f"Bearer {token}"}, timeout=30) as c:
            study = c.post("/api/studies", json={
                "name": "Scene viewing", "description": "Free viewing of a street scene.",
                "exclusion": {"max_accuracy_deg": 3.0, "max_data_loss_pct": 25.0},
                "recruitment": {"completion_url": "https://app.prolific.com/submissions/complete?cc=C0DE"},
            }).raise_for_status().json()
            img = np.zeros((360, 640, 3), np.uint8)
            img[:, :, 0] = np.linspace(40, 200, 640, dtype=np.uint8)[None, :]
            img[180:, :, 1] = 120
            buf = io.BytesIO()
            Image.fromarray(img).save(buf, "PNG")
            stim = c.post(f"/api/studies/{study['id']}/stimuli/upload", files={"image": ("scene.png", buf.getvalue(), "image/png")},
                          data={"name": "street scene", "duration_ms": "20000"}).raise_for_status().json()
            links = c.post(f"/api/studies/{study['id']}/links", json={"count": 2, "max_sessions": 20,
                                                                      "label": "Prolific batch 1"}).raise_for_status().json()
            for pid, offset, loss in (("5f1a", 0.01, 0), ("5f2b", 0.02, 10), ("5f3c", 0.12, 0), ("5f4d", 0.015, 3)):
                _session(c, links[0]["token"], pid, offset=offset, loss_every=loss, stim=stim["id"], rng=rng)
            api_before = c.get(f"/api/studies/{study['id']}/dashboard").json()

            shot = tmp_path / "dashboard.png"
            r = subprocess.run([NODE, str(JS), server.url, token, study["name"], links[1]["token"], str(shot)],
                               capture_output=True, text=True, timeout=120, cwd=paths.REPO_ROOT)
            assert r.stdout.strip(), r.stderr[-3000:]
            out = json.loads(r.stdout.strip().splitlines()[-1])
            assert out.get("done"), out
            assert out["blocked"] == [] and out["errors"] == [], out

            # the table shows the API's figures and flags
            by_id = {x["id"]: x for x in api_before["sessions"]}
            assert [row["id"] for row in out["before"]] == list(by_id)
            for row in out["before"]:
                x = by_id[row["id"]]
                assert row["excluded"] == x["excluded"]
                assert row["cells"][4] == f"PROLIFIC_PID={x['url_params']['PROLIFIC_PID']}"
                assert row["cells"][6] == f"{x['accuracy_deg']:.2f}" and row["cells"][9] == f"{x['data_loss_pct']:.1f}"
            assert [x["excluded"] for x in api_before["sessions"]] == [False, False, True, True]
            assert out["summary"].startswith("4 sessions, 2 included")
            assert len(out["afterLive"]) == 5 and out["afterLive"][-1]["cells"][4] == "PROLIFIC_PID=live-1"
            # settings saved through the page: 30 deg now; the inaccurate session is included
            assert c.get(f"/api/studies/{study['id']}").json()["exclusion"]["max_accuracy_deg"] == 30.0
            flags = {row["id"]: row["excluded"] for row in out["afterSettings"]}
            assert flags[out["before"][2]["id"]] is False
            # the link was revoked, the session deleted with an audit record
            assert [lk["revoked"] for lk in c.get(f"/api/studies/{study['id']}/links").json()
                    if lk["id"] == out["revokedLink"]] == [True]
            assert c.get(f"/api/sessions/{out['deleted']}").status_code == 404
            audit = c.get(f"/api/studies/{study['id']}/withdrawals").json()
            assert [(a["session_id"], a["reason"]) for a in audit] == [(out["deleted"], "participant withdrew (browser test)")]
            assert out["withdrawals"][0][0] == str(out["deleted"])
            assert out["deleted"] not in [row["id"] for row in out["afterDelete"]]
            assert out["heatmaps"] and out["heatmaps"][0][1] > 300
            assert shot.stat().st_size > 20_000
            if os.environ.get("WEBEYETRACK_DOCS_SCREENSHOT") == "1":
                dest = paths.REPO_ROOT / "docs" / "study" / "dashboard.png"
                dest.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(shot, dest)
    finally:
        server.stop()
