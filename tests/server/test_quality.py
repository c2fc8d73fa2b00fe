"""Quality figures against hand-computed geometry, and the report + plots end to end."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
from PIL import Image
from webeyetrack.server.quality import stream_quality, validation_summary

from tests.server.conftest import batch, bearer

SCREEN = {"width_px": 1600, "height_px": 900, "width_cm": 40.0, "height_cm": 22.5}


def test_accuracy_and_precision_match_geometry():
    # target at the centre; gaze 2 cm to the right at 50 cm; samples alternate +-0.5 cm
    dx = 2.0 / 40.0
    jitter = 0.5 / 40.0
    samples = [{"t_ms": i * 33.0, "x": dx + (jitter if i % 2 else -jitter), "y": 0.0} for i in range(20)]
    val = {"viewing_distance_cm": 50.0, "points": [{"target_x": 0.0, "target_y": 0.0, "samples": samples}]}
    s = validation_summary(val, SCREEN, 60.0)
    assert s.accuracy_cm == pytest.approx(2.0, abs=1e-9)
    # accuracy = mean offset of each sample (1.5 and 2.5 cm), not the offset of the mean gaze (2 cm)
    per_sample = (math.degrees(math.atan2(1.5, 50.0)) + math.degrees(math.atan2(2.5, 50.0))) / 2
    assert s.accuracy_deg == pytest.approx(per_sample, abs=1e-9)
    assert abs(s.accuracy_deg - math.degrees(math.atan2(2.0, 50.0))) > 1e-4
    # consecutive samples are 1 cm apart around x = 2 cm, at 50 cm distance
    a = math.degrees(math.atan2(2.5, 50) - math.atan2(1.5, 50))
    assert s.precision_rms_s2s_deg == pytest.approx(a, rel=1e-3)
    assert s.precision_sd_deg == pytest.approx(a / 2, rel=2e-2)
    assert s.viewing_distance_cm == 50.0 and not s.screen_size_assumed


def test_off_centre_target_uses_ray_angles_and_assumed_screen():
    # no physical size: 96 CSS px per inch -> 1600 px = 42.333 cm; study distance 60 cm
    tx = 0.25
    val = {"points": [{"target_x": tx, "target_y": 0.0, "samples": [{"t_ms": 0.0, "x": tx + 0.05, "y": 0.0}]}]}
    s = validation_summary(val, {"width_px": 1600, "height_px": 900}, 60.0)
    w = 1600 / (96 / 2.54)
    expected = math.degrees(math.atan2((tx + 0.05) * w, 60) - math.atan2(tx * w, 60))
    assert s.screen_size_assumed and s.screen_width_cm == pytest.approx(w)
    assert s.accuracy_deg == pytest.approx(expected, abs=1e-9)
    assert s.points[0].precision_rms_s2s_deg is None  # one sample has no sample-to-sample precision


def test_stream_quality_loss_and_rate():
    t = np.arange(300) * (1000 / 30)  # 10 s at 30 Hz
    valid = np.ones(300, bool)
    valid[::10] = False
    q = stream_quality(t, valid)
    assert q.data_loss_pct == pytest.approx(10.0)
    assert q.effective_rate_hz == pytest.approx(270 / (299 / 30))
    assert q.median_interval_ms == pytest.approx(1000 / 30)
    assert stream_quality(np.array([]), np.array([], bool)).data_loss_pct is None


def test_report_and_plots(env):
    buf = io.BytesIO()
    Image.new("RGB", (320, 240), "white").save(buf, "JPEG")
    study = env.study()
    stim = env.client.post(f"/api/studies/{study['id']}/stimuli/upload", headers=env.auth,
                           files={"image": ("s.jpg", buf.getvalue(), "image/jpeg")}, data={"name": "white"}).json()
    tok = env.session(env.link(study["id"])["token"], width_cm=40.0, height_cm=22.5)
    targets = [(0.0, 0.0), (-0.4, -0.4), (0.4, 0.4)]
    val = {"points": [{"target_x": x, "target_y": y, "samples": [
        {"t_ms": 10.0 * i, "x": x + 0.01, "y": y - 0.01} for i in range(30)]} for x, y in targets]}
    r = env.client.post("/api/participant/session/validation", json=val, headers=bearer(tok))
    assert r.status_code == 200 and r.json()["accuracy_deg"] > 0
    onset = [{"t_ms": 0.0, "kind": "stimulus_onset", "stimulus_id": stim["id"]}]
    b0 = batch(0, markers=onset)
    b0["samples"][3].update(x=None, y=None, state="noFace")
    env.client.post("/api/participant/session/batches", json=b0, headers=bearer(tok))
    env.client.post("/api/participant/session/batches", json=batch(1), headers=bearer(tok))
    env.client.post("/api/participant/session/finish", json={"status": "completed"}, headers=bearer(tok))
    sid = env.client.get(f"/api/studies/{study['id']}/sessions", headers=env.auth).json()[0]
    assert sid["status"] == "completed"
    rep = env.client.get(f"/api/sessions/{sid['id']}/report", headers=env.auth).json()
    assert rep["n_samples"] == 60 and rep["n_valid_samples"] == 59
    assert rep["data_loss_pct"] == pytest.approx(100 / 60)
    assert rep["validation"]["points"][0]["accuracy_cm"] == pytest.approx(math.hypot(0.4, 0.225))
    assert set(rep["plots"]) == {"timeline", "validation", f"heatmap_{stim['id']}"}
    for url in rep["plots"].values():
        png = env.client.get(url, headers=env.auth)
        assert png.status_code == 200 and png.content[:8] == b"\x89PNG\r\n\x1a\n"
        assert Image.open(io.BytesIO(png.content)).size[0] >= 600


def test_upload_rejects_non_images_and_oversize(env):
    study = env.study()
    url = f"/api/studies/{study['id']}/stimuli/upload"
    r = env.client.post(url, headers=env.auth, files={"image": ("x.png", b"not an image", "image/png")},
                        data={"name": "x"})
    assert r.status_code == 422
    buf = io.BytesIO()
    Image.new("RGB", (10, 10)).save(buf, "GIF")
    r = env.client.post(url, headers=env.auth, files={"image": ("x.gif", buf.getvalue(), "image/gif")},
                        data={"name": "x"})
    assert r.status_code == 415
    r = env.client.post(url, headers=env.auth, files={"image": ("x.png", b"\0" * 9_000_000, "image/png")},
                        data={"name": "x"})
    assert r.status_code == 413
