"""Storage behaviour on both backends (SQLite WAL and a throwaway PostgreSQL): migrations,
exactly-once ingestion, and exports of what was stored."""

from __future__ import annotations

import io
import json
import threading
import zipfile

import pandas as pd
from sqlalchemy import inspect, text
from webeyetrack.server import migrate

from tests.server.conftest import batch, bearer


def _head() -> str:
    from alembic.script import ScriptDirectory

    return ScriptDirectory.from_config(migrate.alembic_config()).get_current_head()


def test_migrations_create_schema_and_are_idempotent(backend_env):
    engine = backend_env.app.state.db.engine
    head = _head()
    assert head >= "0003" and migrate.current_revision(engine) == head
    tables = set(inspect(engine).get_table_names())
    assert {"researchers", "studies", "stimuli", "participant_links", "sessions", "ingest_batches",
            "gaze_samples", "markers", "fixations", "rate_limits", "alembic_version"} <= tables
    migrate.upgrade(engine)  # running again at the next start changes nothing
    assert migrate.current_revision(engine) == head
    if backend_env.app.state.db.is_sqlite:
        with engine.connect() as c:
            assert c.execute(text("PRAGMA journal_mode")).scalar() == "wal"


def test_batches_are_stored_exactly_once(backend_env):
    e = backend_env
    study = e.study()
    tok = e.session(e.link(study["id"])["token"])
    h = bearer(tok)
    marker = [{"t_ms": 5.0, "kind": "custom", "label": "start"}]
    r = e.client.post("/api/participant/session/batches", json=batch(0, markers=marker), headers=h)
    assert r.status_code == 201 and r.json() == {"seq": 0, "duplicate": False, "stored_samples": 30,
                                                 "stored_markers": 1}
    # a retry of an acknowledged batch is acknowledged again but stores nothing
    r = e.client.post("/api/participant/session/batches", json=batch(0, markers=marker), headers=h)
    assert r.status_code == 200 and r.json()["duplicate"] is True
    # the same seq with other content is refused
    r = e.client.post("/api/participant/session/batches", json=batch(0, n=5), headers=h)
    assert r.status_code == 409
    # batches may arrive out of order
    for seq in (2, 1):
        assert e.client.post("/api/participant/session/batches", json=batch(seq), headers=h).status_code == 201
    sessions = e.client.get(f"/api/studies/{study['id']}/sessions", headers=e.auth).json()
    assert [(s["n_samples"], s["n_markers"], s["n_batches"]) for s in sessions] == [(90, 1, 3)]
    with e.app.state.db.engine.connect() as c:
        assert c.execute(text("SELECT count(*) FROM gaze_samples")).scalar() == 90
        assert c.execute(text("SELECT count(DISTINCT t_ms) FROM gaze_samples")).scalar() == 90


def test_concurrent_retries_of_one_batch_store_it_once(backend_env):
    e = backend_env
    tok = e.session(e.link(e.study()["id"])["token"])
    codes: list[int] = []

    def send():
        codes.append(e.client.post("/api/participant/session/batches", json=batch(7), headers=bearer(tok)).status_code)

    threads = [threading.Thread(target=send) for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(codes) == [200] * 5 + [201]
    with e.app.state.db.engine.connect() as c:
        assert c.execute(text("SELECT count(*) FROM gaze_samples")).scalar() == 30


def test_exports_contain_the_stored_samples(backend_env):
    e = backend_env
    study = e.study(name="Faces 1")
    stim = e.client.post(f"/api/studies/{study['id']}/stimuli",
                         json={"name": "page", "url": "https://example.org/a.png"}, headers=e.auth).json()
    tok = e.session(e.link(study["id"])["token"], width_cm=34.0, height_cm=19.0)
    markers = [{"t_ms": 0.0, "kind": "stimulus_onset", "stimulus_id": stim["id"]},
               {"t_ms": 900.0, "kind": "stimulus_offset", "stimulus_id": stim["id"]}]
    e.client.post("/api/participant/session/batches", json=batch(0, markers=markers), headers=bearer(tok))
    sid = e.client.get(f"/api/studies/{study['id']}/sessions", headers=e.auth).json()[0]["id"]

    csv = e.client.get(f"/api/sessions/{sid}/export/csv", headers=e.auth)
    assert csv.status_code == 200 and csv.headers["content-type"].startswith("text/csv")
    df = pd.read_csv(io.StringIO(csv.text))
    assert len(df) == 30 and {"t_ms", "x", "y", "x_px", "y_px", "state"} <= set(df.columns)
    assert abs(df["x_px"].iloc[0] - (df["x"].iloc[0] + 0.5) * 1600) < 1e-6

    pq = e.client.get(f"/api/studies/{study['id']}/export/parquet?table=markers", headers=e.auth)
    mk = pd.read_parquet(io.BytesIO(pq.content))
    assert list(mk["kind"]) == ["stimulus_onset", "stimulus_offset"]

    z = zipfile.ZipFile(io.BytesIO(e.client.get(f"/api/studies/{study['id']}/export/bids", headers=e.auth).content))
    stem = f"sub-{sid:04d}/beh/sub-{sid:04d}_task-Faces1"
    side = json.loads(z.read(f"{stem}_recording-eye1_physio.json"))
    tsv = pd.read_csv(z.open(f"{stem}_recording-eye1_physio.tsv.gz"), sep="\t", header=None, names=side["Columns"],
                      na_values="n/a", compression="gzip")
    assert len(tsv) == 30 and side["PhysioType"] == "eyetrack"
    assert side["ScreenSize"] == [0.34, 0.19] and side["ScreenSizeAssumed"] is False
    assert side["timestamp"]["Units"] == "ms" and side["SamplingFrequency"] > 29
    ev = pd.read_csv(z.open(f"{stem}_events.tsv"), sep="\t")
    assert list(ev["onset"]) == [0.0] and list(ev["duration"]) == [0.9]
    assert "dataset_description.json" in z.namelist()
