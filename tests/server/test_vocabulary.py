"""One sample-state vocabulary from the tracker to the export, the old wire names still accepted,
the migration that renames stored states, and head pose + fixations uploaded with the samples."""

from __future__ import annotations

import io
import typing

import pandas as pd
from sqlalchemy import create_engine, text
from webeyetrack.server import migrate, schemas
from webeyetrack.server.export import STATE_LEVELS

from tests.server.conftest import batch, bearer
from webeyetrack.tracker import GAZE_STATES


def test_one_vocabulary_everywhere():
    assert tuple(typing.get_args(schemas.SampleState)) == GAZE_STATES
    assert tuple(STATE_LEVELS) == GAZE_STATES
    assert set(schemas.LEGACY_STATES.values()) <= set(GAZE_STATES)
    js = open("web/src/tracker/sample.js", encoding="utf-8").read()
    assert "GAZE_STATES = Object.freeze(['ok', 'blink', 'noFace', 'uncalibrated'])" in js


def test_old_wire_names_are_stored_under_the_new_ones(env):
    tok = env.session(env.link(env.study()["id"])["token"])
    b = batch(0, n=4)
    for s, st in zip(b["samples"], ["open", "closed", "lost", "uncalibrated"], strict=True):
        s["state"] = st
        if st != "open":
            s.update(x=None, y=None)
    assert env.client.post("/api/participant/session/batches", json=b, headers=bearer(tok)).status_code == 201
    bad = batch(1, n=1)
    bad["samples"][0]["state"] = "gazing"
    assert env.client.post("/api/participant/session/batches", json=bad, headers=bearer(tok)).status_code == 422
    with env.app.state.db.engine.connect() as c:
        states = [r[0] for r in c.execute(text("SELECT state FROM gaze_samples ORDER BY idx"))]
    assert states == ["ok", "blink", "noFace", "uncalibrated"]


def test_migration_renames_stored_states(tmp_path):
    engine = create_engine(f"sqlite:///{tmp_path / 'old.db'}")
    migrate.upgrade(engine, "0002")
    with engine.begin() as c:
        c.execute(text("INSERT INTO researchers (id, name, token_hash, active, created_at) "
                       "VALUES (1, 'r', 'h', 1, '2026-01-01')"))
        c.execute(text("INSERT INTO studies (id, researcher_id, name, description, consent_text, screen, calibration, "
                       "created_at) VALUES (1, 1, 's', '', '', '{}', '{}', '2026-01-01')"))
        c.execute(text("INSERT INTO sessions (id, study_id, token_hash, status, device, screen, gaze_source, started_at) "
                       "VALUES (1, 1, 'h2', 'started', '{}', '{}', '', '2026-01-01')"))
        for i, st in enumerate(["open", "closed", "lost"]):
            c.execute(text("INSERT INTO gaze_samples (session_id, seq, idx, t_ms, state) VALUES (1, 0, :i, :t, :s)"),
                      {"i": i, "t": float(i), "s": st})
    migrate.upgrade(engine)
    with engine.connect() as c:
        assert [r[0] for r in c.execute(text("SELECT state FROM gaze_samples ORDER BY idx"))] == ["ok", "blink", "noFace"]
    engine.dispose()


def test_head_pose_and_fixations_are_uploaded_and_exported(env):
    study = env.study()
    tok = env.session(env.link(study["id"])["token"])
    b = batch(0, n=3)
    for i, s in enumerate(b["samples"]):
        s.update(head_yaw_deg=5.0 + i, head_pitch_deg=-3.0, head_roll_deg=1.5, head_x_cm=0.5, head_y_cm=2.0,
                 head_z_cm=58.0 + i, distance_cm=60.0, fixation_id=7)
    b["fixations"] = [{"fixation_id": 7, "onset_ms": 0.0, "duration_ms": 66.7, "x": -0.09, "y": 0.05, "n_samples": 3}]
    r = env.client.post("/api/participant/session/batches", json=b, headers=bearer(tok))
    assert r.status_code == 201, r.text
    b2 = batch(1, n=1)
    b2["samples"][0]["head_yaw_deg"] = 400.0  # out of range
    assert env.client.post("/api/participant/session/batches", json=b2, headers=bearer(tok)).status_code == 422
    sid = env.client.get(f"/api/studies/{study['id']}/sessions", headers=env.auth).json()[0]["id"]
    smp = pd.read_csv(io.BytesIO(env.client.get(f"/api/sessions/{sid}/export/csv", headers=env.auth).content))
    assert smp["head_yaw_deg"].tolist() == [5.0, 6.0, 7.0] and smp["head_z_cm"].tolist() == [58.0, 59.0, 60.0]
    assert set(smp["state"]) == {"ok"}
    fx = pd.read_parquet(io.BytesIO(env.client.get(f"/api/sessions/{sid}/export/parquet?table=fixations",
                                                   headers=env.auth).content))
    assert fx[["fixation_id", "onset_ms", "duration_ms", "n_samples"]].values.tolist() == [[7, 0.0, 66.7, 3]]
