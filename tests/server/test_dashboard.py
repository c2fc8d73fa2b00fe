"""The study dashboard: quality per session with the exclusion flag from the study's thresholds,
pooled heatmaps over the included sessions only, and audited deletion of a withdrawn session."""

from __future__ import annotations

import io

from PIL import Image
from sqlalchemy import text

from tests.server.conftest import batch, bearer


def record(env, link, *, offset: float, lost_every: int = 0, validate: bool = True, stim_id: int | None = None):
    tok = env.session(link, width_cm=40.0, height_cm=22.5)
    h = bearer(tok)
    if validate:
        val = {"points": [{"target_x": x, "target_y": y, "samples": [
            {"t_ms": 10.0 * i, "x": x + offset, "y": y, "state": "ok"} for i in range(20)]}
            for x, y in ((0.0, 0.0), (-0.3, 0.3))]}
        assert env.client.post("/api/participant/session/validation", json=val, headers=h).status_code == 200
    markers = [{"t_ms": 0.0, "kind": "stimulus_onset", "stimulus_id": stim_id},
               {"t_ms": 2000.0, "kind": "stimulus_offset", "stimulus_id": stim_id}] if stim_id else []
    for seq in range(2):
        b = batch(seq, markers=markers if seq == 0 else None)
        if lost_every:
            for i, s in enumerate(b["samples"]):
                if i % lost_every == 0:
                    s.update(state="noFace", x=None, y=None)
        assert env.client.post("/api/participant/session/batches", json=b, headers=h).status_code == 201
    return tok


def test_dashboard_flags_and_pools_only_included_sessions(env):
    study = env.study(exclusion={"max_accuracy_deg": 3.0, "max_data_loss_pct": 20.0, "min_sampling_rate_hz": 5.0,
                                 "require_validation": True})
    buf = io.BytesIO()
    Image.new("RGB", (400, 300), "white").save(buf, "PNG")
    stim = env.client.post(f"/api/studies/{study['id']}/stimuli/upload", headers=env.auth,
                           files={"image": ("w.png", buf.getvalue(), "image/png")}, data={"name": "white"}).json()
    link = env.link(study["id"], max_sessions=10)["token"]
    record(env, link, offset=0.01, stim_id=stim["id"])                  # good
    record(env, link, offset=0.15, stim_id=stim["id"])                  # inaccurate
    record(env, link, offset=0.01, lost_every=2, stim_id=stim["id"])    # 50 % data loss
    record(env, link, offset=0.0, validate=False, stim_id=stim["id"])   # never validated
    d = env.client.get(f"/api/studies/{study['id']}/dashboard", headers=env.auth).json()
    rows = d["sessions"]
    assert [r["excluded"] for r in rows] == [False, True, True, True] and d["n_included"] == 1
    assert rows[1]["exclusion_reasons"][0].startswith("accuracy") and "data loss 50.0% > 20%" in rows[2]["exclusion_reasons"]
    assert rows[3]["exclusion_reasons"] == ["no validation"]
    # the same accuracy as the session's own report (one metric)
    rep = env.client.get(f"/api/sessions/{rows[1]['id']}/report", headers=env.auth).json()
    assert rows[1]["accuracy_deg"] == rep["validation"]["accuracy_deg"]
    assert rows[0]["data_loss_pct"] == 0.0 and abs(rows[0]["effective_sampling_rate_hz"] - rep["effective_sampling_rate_hz"]) < 1e-9
    r = env.client.get(d["heatmaps"][str(stim["id"])], headers=env.auth)
    assert r.status_code == 200 and r.content.startswith(b"\x89PNG")
    assert r.headers["x-sessions"] == str(rows[0]["id"]) and r.headers["x-gaze-samples"] == "60"
    # loosen the thresholds: more sessions are included and pooled
    r = env.client.patch(f"/api/studies/{study['id']}", headers=env.auth,
                         json={"exclusion": {"max_accuracy_deg": 30.0, "max_data_loss_pct": 60.0, "require_validation": False}})
    assert r.status_code == 200
    d = env.client.get(f"/api/studies/{study['id']}/dashboard", headers=env.auth).json()
    assert d["n_included"] == 4
    r = env.client.get(d["heatmaps"][str(stim["id"])], headers=env.auth)
    assert r.headers["x-gaze-samples"] == str(60 * 3 + 30)


def test_withdrawal_deletes_one_session_and_is_audited(backend_env):
    env = backend_env
    study = env.study()
    link = env.link(study["id"], max_sessions=5)["token"]
    keep = record(env, link, offset=0.01)
    gone = record(env, link, offset=0.01)
    sid_keep, sid_gone = [s["id"] for s in env.client.get(f"/api/studies/{study['id']}/sessions", headers=env.auth).json()]
    other = env.client.post("/api/participant/session/batches", json=batch(5), headers=bearer(gone))
    assert other.status_code == 201
    r = env.client.delete(f"/api/sessions/{sid_gone}?reason=participant withdrew by e-mail", headers=env.auth)
    assert r.status_code == 200, r.text
    w = r.json()
    assert (w["session_id"], w["n_samples"], w["researcher_name"]) == (sid_gone, 90, "alice")
    assert env.client.get(f"/api/sessions/{sid_gone}", headers=env.auth).status_code == 404
    assert env.client.delete(f"/api/sessions/{sid_gone}", headers=env.auth).status_code == 404
    with env.app.state.db.engine.connect() as c:
        for table in ("gaze_samples", "markers", "fixations", "ingest_batches"):
            assert c.execute(text(f"SELECT count(*) FROM {table} WHERE session_id = :s"), {"s": sid_gone}).scalar() == 0
        assert c.execute(text("SELECT count(*) FROM gaze_samples WHERE session_id = :s"), {"s": sid_keep}).scalar() == 60
    assert env.client.post("/api/participant/session/batches", json=batch(9), headers=bearer(gone)).status_code == 401  # unknown token now
    assert env.client.post("/api/participant/session/batches", json=batch(9), headers=bearer(keep)).status_code == 201
    audit = env.client.get(f"/api/studies/{study['id']}/withdrawals", headers=env.auth).json()
    assert [(a["session_id"], a["reason"]) for a in audit] == [(sid_gone, "participant withdrew by e-mail")]
    assert env.client.get(f"/api/studies/{study['id']}/dashboard", headers=env.auth).json()["withdrawals"] == audit
    # another researcher can neither delete nor see it
    from webeyetrack.server.cli import create_researcher

    bob = {"Authorization": f"Bearer {create_researcher(env.app.state.db, 'bob')}"}
    assert env.client.delete(f"/api/sessions/{sid_keep}", headers=bob).status_code == 404
    assert env.client.get(f"/api/studies/{study['id']}/withdrawals", headers=bob).status_code == 404
