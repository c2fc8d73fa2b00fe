"""Consented webcam recordings (issue #16): study settings, the consent rule, resumable exactly-once
chunk upload (retries, duplicates, conflicts, damaged chunks, size and quota limits), completion,
the dataset export, deletion on request and on withdrawal, and retention."""

from __future__ import annotations

import csv
import datetime as dt
import hashlib
import io
import json
import zipfile

import pytest
from webeyetrack.server import models
from webeyetrack.server.recordings import purge_expired

from tests.server.conftest import bearer

CONSENT = "I agree that a video of my face is recorded and kept for 30 days."
BASE = "/api/participant/session/recordings"


def sha(b: bytes | str) -> str:
    return hashlib.sha256(b.encode() if isinstance(b, str) else b).hexdigest()


def recording_on(e, **over) -> dict:
    return {"enabled": True, "consent_text": CONSENT, **over}


def start_body(uid="rec-0001-abcd", text=CONSENT, accepted=True) -> dict:
    return {"uid": uid, "consent": {"text_sha256": sha(text), "accepted": accepted, "accepted_at_ms": 1234.5},
            "mime_type": "video/webm;codecs=vp8",
            "screen": {"width_cm": 34.5, "height_cm": 19.4, "width_px": 1600, "height_px": 900,
                       "camera_offset_cm": [0.0, -1.0]},
            "device": {"user_agent": "pytest", "hardware_concurrency": 4, "video_width": 640, "video_height": 480,
                       "frame_rate": 30.0}}


def put(e, h, uid, index, data: bytes, digest: str | None = None):
    return e.client.put(f"{BASE}/{uid}/chunks/{index}", content=data,
                        headers={**h, "Content-Type": "application/octet-stream",
                                 "X-Content-Sha256": digest if digest is not None else sha(data)})


def timeline(n=3) -> dict:
    return {"frames": [{"i": i, "media_time_ms": i * 33.3, "task": "grid", "target": [0.1 * i - 0.1, -0.2],
                        "instruction": None, "prediction": {"state": "ok", "x": 0.05 * i, "y": -0.1}}
                       for i in range(n)] + [{"i": n, "media_time_ms": n * 33.3, "task": None, "target": None,
                                              "instruction": "lean_in", "prediction": None}],
            "events": [{"t_ms": 0.0, "kind": "task_start", "label": "grid"}]}


def _with_recording(env):
    study = env.study(recording=recording_on(env))
    h = bearer(env.session(env.link(study["id"])["token"]))
    sid = env.client.get(f"/api/studies/{study['id']}/sessions", headers=env.auth).json()[0]["id"]
    return env, study, h, sid


@pytest.fixture
def rec_env(env):
    """A study with recording on, one session; returns (env, study, session headers, session id)."""
    return _with_recording(env)


@pytest.fixture
def rec_backend_env(backend_env):
    """The same on SQLite and on PostgreSQL."""
    return _with_recording(backend_env)


def test_settings_default_off_and_public_study_shows_no_limits(env):
    study = env.study()
    assert study["recording"] == {"enabled": False, "consent_text": "", "retention_days": 30,
                                  "max_bytes_per_study": 2_000_000_000, "tasks": ["grid", "pursuit", "head"]}
    link = env.link(study["id"])["token"]
    pub = env.client.post("/api/participant/study", json={"link_token": link}).json()
    assert pub["recording"] == {"enabled": False, "consent_text": "", "tasks": []}
    # enabling needs a consent text; a task named twice is refused
    r = env.client.patch(f"/api/studies/{study['id']}", json={"recording": {"enabled": True}}, headers=env.auth)
    assert r.status_code == 422 and "consent_text" in r.text
    r = env.client.patch(f"/api/studies/{study['id']}", json={"recording": recording_on(env, tasks=["grid", "grid"])},
                         headers=env.auth)
    assert r.status_code == 422
    r = env.client.patch(f"/api/studies/{study['id']}",
                         json={"recording": recording_on(env, tasks=["pursuit"], retention_days=7)}, headers=env.auth)
    assert r.status_code == 200 and r.json()["recording"]["retention_days"] == 7
    pub = env.client.post("/api/participant/study", json={"link_token": link}).json()
    assert pub["recording"] == {"enabled": True, "consent_text": CONSENT, "tasks": ["pursuit"]}


def test_recording_needs_the_study_on_and_this_exact_consent(env):
    study = env.study()  # recording off
    h = bearer(env.session(env.link(study["id"])["token"]))
    r = env.client.post(BASE, json=start_body(), headers=h)
    assert r.status_code == 403 and "does not record" in r.json()["detail"]
    env.client.patch(f"/api/studies/{study['id']}", json={"recording": recording_on(env)}, headers=env.auth)
    r = env.client.post(BASE, json=start_body(text=CONSENT + " (old version)"), headers=h)
    assert r.status_code == 403 and "SHA-256" in r.json()["detail"]
    r = env.client.post(BASE, json=start_body(accepted=False), headers=h)
    assert r.status_code == 403 and "not accepted" in r.json()["detail"]
    assert env.client.post(BASE, json=start_body(uid="short"), headers=h).status_code == 422
    assert env.client.post(BASE, json=start_body(uid="../../etc/passwd1"), headers=h).status_code == 422
    # no row, no file: nothing of a refused recording is kept
    with env.app.state.db.read() as s:
        assert s.query(models.Recording).count() == 0
    assert not (env.settings.data_dir / "recordings").exists()
    r = env.client.post(BASE, json=start_body(), headers=h)
    assert r.status_code == 201 and r.json() == {"uid": "rec-0001-abcd", "chunks": [], "bytes": 0, "complete": False}
    with env.app.state.db.read() as s:
        rec = s.query(models.Recording).one()
        assert rec.consent["text"] == CONSENT and rec.consent["text_sha256"] == sha(CONSENT)
    # without a session token: 401
    assert env.client.post(BASE, json=start_body()).status_code == 401


def test_chunks_are_stored_exactly_once_and_a_reload_resumes(rec_backend_env):
    e, study, h, sid = rec_backend_env
    uid = "rec-0001-abcd"
    assert e.client.post(BASE, json=start_body(uid), headers=h).status_code == 201
    parts = [bytes([i]) * (1000 + i) for i in range(4)]
    r = put(e, h, uid, 0, parts[0])
    assert r.status_code == 201 and r.json() == {"uid": uid, "index": 0, "bytes": 1000, "duplicate": False}
    r = put(e, h, uid, 0, parts[0])  # a retry (the ack was lost)
    assert r.status_code == 200 and r.json()["duplicate"] is True
    r = put(e, h, uid, 0, parts[1])  # other bytes under a stored index
    assert r.status_code == 409 and "other bytes" in r.json()["detail"]
    r = put(e, h, uid, 1, parts[1], digest=sha(b"something else"))  # damaged on the way
    assert r.status_code == 400 and "sha256" in r.json()["detail"]
    r = e.client.put(f"{BASE}/{uid}/chunks/1", content=parts[1], headers=h)  # no hash header
    assert r.status_code == 400 and "X-Content-Sha256" in r.json()["detail"]
    assert put(e, h, uid, 2, parts[2]).status_code == 201  # out of order is fine
    assert put(e, h, "rec-unknown-1", 0, parts[0]).status_code == 404
    # the page reloads: the same uid resumes with the stored state
    r = e.client.post(BASE, json=start_body(uid), headers=h)
    assert r.status_code == 200 and r.json() == {"uid": uid, "chunks": [0, 2], "bytes": 2002, "complete": False}
    assert e.client.get(f"{BASE}/{uid}", headers=h).json() == r.json()
    # another session cannot see or write this recording
    h2 = bearer(e.session(e.link(study["id"])["token"]))
    assert e.client.get(f"{BASE}/{uid}", headers=h2).status_code == 404
    assert put(e, h2, uid, 1, parts[1]).status_code == 404
    # on disk: one file per stored chunk, with exactly its bytes; nothing else
    d = e.settings.data_dir / "recordings" / str(study["id"]) / str(sid) / uid
    files = sorted(p.name for p in d.iterdir())
    assert files == [f"000000-{sha(parts[0])}.chunk", f"000002-{sha(parts[2])}.chunk"]
    assert (d / files[1]).read_bytes() == parts[2]


def test_chunk_over_8_mib_is_413_and_not_stored(rec_env):
    e, _, h, _ = rec_env
    uid = "rec-big-0001"
    e.client.post(BASE, json=start_body(uid), headers=h)
    big = b"\0" * (8 * 1024 * 1024 + 1)
    r = put(e, h, uid, 0, big)
    assert r.status_code == 413 and "larger than" in r.json()["detail"]
    ok = b"\1" * (8 * 1024 * 1024)  # exactly 8 MiB is allowed (more than the 2 MB JSON limit)
    assert put(e, h, uid, 0, ok).status_code == 201
    assert e.client.get(f"{BASE}/{uid}", headers=h).json()["chunks"] == [0]


def test_study_quota_is_507_with_a_clear_message(env):
    study = env.study(recording=recording_on(env, max_bytes_per_study=2500))
    h = bearer(env.session(env.link(study["id"])["token"]))
    h2 = bearer(env.session(env.link(study["id"])["token"]))
    env.client.post(BASE, json=start_body("rec-quota-1"), headers=h)
    env.client.post(BASE, json=start_body("rec-quota-2"), headers=h2)
    assert put(env, h, "rec-quota-1", 0, b"a" * 1500).status_code == 201
    r = put(env, h2, "rec-quota-2", 0, b"b" * 1001)  # the study's total, not the session's
    assert r.status_code == 507
    body = r.json()
    assert "storage is full" in body["detail"] and body["used_bytes"] == 1500 and body["max_bytes"] == 2500
    assert put(env, h2, "rec-quota-2", 0, b"b" * 1000).status_code == 201  # exactly full is fine
    assert env.client.get(f"{BASE}/rec-quota-2", headers=h2).json()["bytes"] == 1000
    # the refused chunk left no file behind
    files = list((env.settings.data_dir / "recordings").rglob("*.chunk"))
    assert sorted(p.stat().st_size for p in files) == [1000, 1500]


def test_complete_checks_every_chunk_and_the_hash_and_is_idempotent(rec_backend_env):
    e, _, h, _ = rec_backend_env
    uid = "rec-done-0001"
    e.client.post(BASE, json=start_body(uid), headers=h)
    parts = [b"webm-header" + bytes(range(256)) * 4, b"cluster-1" * 300, b"cluster-2" * 200]
    whole = b"".join(parts)
    put(e, h, uid, 0, parts[0])
    put(e, h, uid, 2, parts[2])
    r = e.client.post(f"{BASE}/{uid}/complete", json={"chunk_count": 3, "sha256": sha(whole), "timeline": timeline()},
                      headers=h)
    assert r.status_code == 409 and r.json()["missing"] == [1] and "missing" in r.json()["detail"]
    put(e, h, uid, 1, parts[1])
    r = e.client.post(f"{BASE}/{uid}/complete", json={"chunk_count": 3, "sha256": sha(b"other"), "timeline": timeline()},
                      headers=h)
    assert r.status_code == 409 and r.json()["stored_sha256"] == sha(whole)
    r = e.client.post(f"{BASE}/{uid}/complete", json={"chunk_count": 2, "sha256": sha(parts[0] + parts[1]),
                                                      "timeline": timeline()}, headers=h)
    assert r.status_code == 409 and r.json()["extra"] == [2]
    bad = timeline()
    bad["frames"][1]["i"] = 0  # indices must increase
    assert e.client.post(f"{BASE}/{uid}/complete", json={"chunk_count": 3, "sha256": sha(whole), "timeline": bad},
                         headers=h).status_code == 422
    good = {"chunk_count": 3, "sha256": sha(whole), "timeline": timeline()}
    r = e.client.post(f"{BASE}/{uid}/complete", json=good, headers=h)
    assert r.status_code == 200 and r.json() == {"uid": uid, "complete": True, "bytes": len(whole), "frames": 4}
    assert e.client.post(f"{BASE}/{uid}/complete", json=good, headers=h).json() == r.json()  # the same again
    r = e.client.post(f"{BASE}/{uid}/complete", json={**good, "sha256": sha(b"x")}, headers=h)
    assert r.status_code == 409
    assert put(e, h, uid, 3, b"late").status_code == 409  # complete: no more chunks
    assert put(e, h, uid, 0, parts[0]).status_code == 409
    assert e.client.get(f"{BASE}/{uid}", headers=h).json()["complete"] is True


def _upload(e, h, uid, parts, tl=None):
    assert e.client.post(BASE, json=start_body(uid), headers=h).status_code in (200, 201)
    for i, p in enumerate(parts):
        assert put(e, h, uid, i, p).status_code in (200, 201)
    r = e.client.post(f"{BASE}/{uid}/complete", json={"chunk_count": len(parts), "sha256": sha(b"".join(parts)),
                                                      "timeline": tl or timeline()}, headers=h)
    assert r.status_code == 200, r.text


def _dataset(e, study_id) -> zipfile.ZipFile:
    r = e.client.get(f"/api/studies/{study_id}/export/dataset", headers=e.auth)
    assert r.status_code == 200 and r.headers["content-type"] == "application/zip"
    return zipfile.ZipFile(io.BytesIO(r.content))


def test_dataset_export_layout(rec_env):
    e, study, h, sid = rec_env
    parts = [b"\x1aE\xdf\xa3" + b"v" * 5000, b"w" * 3000]
    _upload(e, h, "rec-exp-0001", parts)
    e.client.post(BASE, json=start_body("rec-exp-0002"), headers=h)  # incomplete: not exported
    z = _dataset(e, study["id"])
    name = f"sub-{sid}"
    assert sorted(z.namelist()) == sorted(["dataset.json"] + [f"{name}/{f}" for f in (
        "video.webm", "frames.csv", "events.csv", "screen.json", "device.json", "consent.json")])
    assert z.read(f"{name}/video.webm") == b"".join(parts)
    meta = json.loads(z.read("dataset.json"))
    assert meta["layout"] == "webeyetrack-recordings" and meta["version"] == 1
    assert meta["study"] == {"id": study["id"], "name": "Study A"}
    assert [p["participant"] for p in meta["participants"]] == [name]
    assert meta["participants"][0]["sha256"] == sha(b"".join(parts)) and meta["participants"][0]["frames"] == 4
    rows = list(csv.DictReader(io.StringIO(z.read(f"{name}/frames.csv").decode())))
    assert [int(r["i"]) for r in rows] == [0, 1, 2, 3]
    assert float(rows[2]["target_x"]) == pytest.approx(0.1) and float(rows[2]["target_y"]) == -0.2
    assert float(rows[2]["target_x_cm"]) == pytest.approx(0.1 * 34.5)  # screen-centre origin, cm
    assert float(rows[2]["target_y_cm"]) == pytest.approx(-0.2 * 19.4)
    assert rows[2]["pred_state"] == "ok" and float(rows[2]["pred_x"]) == pytest.approx(0.1)
    assert rows[3]["target_x"] == "" and rows[3]["instruction"] == "lean_in" and rows[3]["pred_state"] == ""
    consent = json.loads(z.read(f"{name}/consent.json"))
    assert consent["text"] == CONSENT and consent["text_sha256"] == sha(CONSENT) and consent["accepted_at_ms"] == 1234.5
    assert json.loads(z.read(f"{name}/screen.json"))["camera_offset_cm"] == [0.0, -1.0]
    assert json.loads(z.read(f"{name}/device.json"))["frame_rate"] == 30.0
    listed = e.client.get(f"/api/studies/{study['id']}/recordings", headers=e.auth).json()
    assert [(x["uid"], x["complete"], x["participant"]) for x in listed] == [
        ("rec-exp-0001", True, name), ("rec-exp-0002", False, name)]
    # the export's temporary file is gone once sent
    assert list((e.settings.data_dir / "recordings" / ".exports").iterdir()) == []


def test_deleting_recordings_on_request_and_by_withdrawal(env):
    study = env.study(recording=recording_on(env))
    tokens = [env.session(env.link(study["id"])["token"]) for _ in range(3)]
    sids = [x["id"] for x in env.client.get(f"/api/studies/{study['id']}/sessions", headers=env.auth).json()]
    for k, t in enumerate(tokens):
        _upload(env, bearer(t), f"rec-del-000{k}", [bytes([k]) * 2000])
    root = env.settings.data_dir / "recordings" / str(study["id"])
    assert sorted(int(p.name) for p in root.iterdir()) == sids
    # only the recordings of session 0, on request: its gaze session stays
    r = env.client.delete(f"/api/sessions/{sids[0]}/recordings?reason=asked by email", headers=env.auth)
    assert r.status_code == 200
    assert r.json()["cause"] == "request" and r.json()["n_recordings"] == 1 and r.json()["bytes"] == 2000
    assert env.client.get(f"/api/sessions/{sids[0]}", headers=env.auth).status_code == 200
    assert env.client.delete(f"/api/sessions/{sids[0]}/recordings", headers=env.auth).status_code == 404
    # session 1 withdraws: the session and its recordings go
    r = env.client.delete(f"/api/sessions/{sids[1]}?reason=withdrew", headers=env.auth)
    assert r.status_code == 200
    assert sorted(int(p.name) for p in root.iterdir()) == [sids[2]]
    with env.app.state.db.read() as s:
        assert [r.session_id for r in s.query(models.Recording).all()] == [sids[2]]
        assert s.query(models.RecordingChunk).count() == 1
    z = _dataset(env, study["id"])
    assert [p["session_id"] for p in json.loads(z.read("dataset.json"))["participants"]] == [sids[2]]
    assert {n.split("/")[0] for n in z.namelist()} == {"dataset.json", f"sub-{sids[2]}"}
    audit = env.client.get(f"/api/studies/{study['id']}/recording-deletions", headers=env.auth).json()
    assert [(a["session_id"], a["cause"], a["reason"]) for a in audit] == [
        (sids[0], "request", "asked by email"), (sids[1], "withdrawal", "withdrew")]
    # another researcher sees none of it
    from webeyetrack.server.cli import create_researcher

    other = bearer(create_researcher(env.app.state.db, "bob"))
    assert env.client.get(f"/api/studies/{study['id']}/export/dataset", headers=other).status_code == 404
    assert env.client.delete(f"/api/sessions/{sids[2]}/recordings", headers=other).status_code == 404
    # deleting the study removes its recordings folder
    assert env.client.delete(f"/api/studies/{study['id']}", headers=env.auth).status_code == 204
    assert not root.exists()


def test_retention_purge_deletes_old_recordings_and_orphans(env, capsys):
    short = env.study(recording=recording_on(env, retention_days=1))
    long = env.study(name="B", recording=recording_on(env, retention_days=60))
    hs = bearer(env.session(env.link(short["id"])["token"]))
    hl = bearer(env.session(env.link(long["id"])["token"]))
    _upload(env, hs, "rec-ret-short", [b"s" * 100])
    _upload(env, hl, "rec-ret-long1", [b"l" * 100])
    orphan = env.settings.data_dir / "recordings" / "999" / "5" / "rec-orphan-01"
    orphan.mkdir(parents=True)
    (orphan / "000000-x.chunk").write_bytes(b"left by a crash")
    db = env.app.state.db
    assert purge_expired(db, env.settings.data_dir)["recordings"] == 0  # nothing is a day old yet
    assert not orphan.exists()  # but the orphan folder went
    two_days = models.utcnow() + dt.timedelta(days=2)
    dry = purge_expired(db, env.settings.data_dir, now=two_days, dry_run=True)
    assert dry["recordings"] == 1
    with db.read() as s:
        assert s.query(models.Recording).count() == 2
    r = purge_expired(db, env.settings.data_dir, now=two_days)
    assert r == {"sessions": 1, "recordings": 1, "bytes": 100, "orphan_dirs": 0}
    with db.read() as s:
        assert [x.uid for x in s.query(models.Recording).all()] == ["rec-ret-long1"]
        audit = s.query(models.RecordingDeletion).one()
        assert audit.cause == "retention" and audit.study_id == short["id"] and audit.researcher_id is None
    assert not (env.settings.data_dir / "recordings" / str(short["id"])).exists()
    assert (env.settings.data_dir / "recordings" / str(long["id"])).exists()
    # the participant's next request sees the recording gone
    assert env.client.get(f"{BASE}/rec-ret-short", headers=hs).status_code == 404


def test_purge_recordings_cli(env, capsys):
    from webeyetrack.cli import main

    study = env.study(recording=recording_on(env, retention_days=1))
    _upload(env, bearer(env.session(env.link(study["id"])["token"])), "rec-cli-0001", [b"c" * 10])
    with env.app.state.db.write() as s:  # age it by three days
        for r in s.query(models.Recording).all():
            r.created_at = models.utcnow() - dt.timedelta(days=3)
    args = ["admin", "--data-dir", str(env.settings.data_dir), "purge-recordings"]
    assert main([*args, "--dry-run"]) == 0
    assert "would delete 1 recording(s) of 1 session(s)" in capsys.readouterr().out
    assert main(args) == 0
    assert "deleted 1 recording(s) of 1 session(s) past their study's retention (10 bytes)" in capsys.readouterr().out
    with env.app.state.db.read() as s:
        assert s.query(models.Recording).count() == 0


def test_a_file_left_without_its_row_is_not_counted_and_a_retry_stores_the_chunk(rec_env):
    """A crash between a chunk file's rename and its row's commit leaves a file no row names: it
    is not a stored chunk (GET does not list it), and the retry stores the chunk."""
    e, study, h, sid = rec_env
    uid = "rec-crash-001"
    e.client.post(BASE, json=start_body(uid), headers=h)
    data = b"chunk zero" * 100
    d = e.settings.data_dir / "recordings" / str(study["id"]) / str(sid) / uid
    d.mkdir(parents=True)
    (d / f"000000-{sha(data)}.chunk").write_bytes(data[:7])  # what a broken write could have left
    (d / ".000000-x.chunk.abc.tmp").write_bytes(b"partial")
    assert e.client.get(f"{BASE}/{uid}", headers=h).json()["chunks"] == []
    r = put(e, h, uid, 0, data)
    assert r.status_code == 201 and r.json()["duplicate"] is False
    assert (d / f"000000-{sha(data)}.chunk").read_bytes() == data
    assert e.client.post(f"{BASE}/{uid}/complete", json={"chunk_count": 1, "sha256": sha(data),
                                                         "timeline": timeline()}, headers=h).status_code == 200
    assert sorted(p.name for p in d.iterdir()) == [f"000000-{sha(data)}.chunk", "timeline.json"]
    assert _dataset(e, study["id"]).read(f"sub-{sid}/video.webm") == data


def test_a_long_timeline_is_accepted_beyond_the_json_limit(rec_env):
    """A 20-minute recording's timeline (36,000 frames, ~6 MB of JSON) passes the 2 MB limit that
    every other JSON body has; predictions far off the screen are kept as the tracker gave them."""
    e, study, h, sid = rec_env
    n = 36_000
    frames = [{"i": i, "media_time_ms": i * 1000 / 30, "task": "pursuit", "target": [0.25, -0.125],
               "instruction": None, "prediction": {"state": "ok", "x": 3.5, "y": -0.25}} for i in range(n)]
    body = {"chunk_count": 1, "sha256": sha(b"v" * 10), "timeline": {"frames": frames, "events": []}}
    assert len(json.dumps(body)) > e.settings.max_request_bytes
    _upload(e, h, "rec-long-0001", [b"v" * 10], tl=body["timeline"])
    rows = _dataset(e, study["id"]).read(f"sub-{sid}/frames.csv").decode().splitlines()
    assert len(rows) == 1 + n and rows[-1].split(",")[-2:] == ["3.5", "-0.25"]


def test_the_server_purges_at_start_up_and_then_every_interval(env):
    import time

    from fastapi.testclient import TestClient
    from webeyetrack.server.app import create_app

    study = env.study(recording=recording_on(env, retention_days=1))
    for k in range(2):
        _upload(env, bearer(env.session(env.link(study["id"])["token"])), f"rec-serve-{k:04d}", [b"x" * 10])

    def age(uid):
        with env.app.state.db.write() as s:
            r = s.query(models.Recording).filter_by(uid=uid).one()
            r.created_at = models.utcnow() - dt.timedelta(days=2)

    def uids():
        with env.app.state.db.read() as s:
            return sorted(r.uid for r in s.query(models.Recording).all())

    age("rec-serve-0000")
    settings = env.settings.model_copy(update={"recording_purge_interval_s": 0.2})
    with TestClient(create_app(settings)):  # start-up (the lifespan) runs the first purge
        deadline = time.monotonic() + 10
        while uids() != ["rec-serve-0001"] and time.monotonic() < deadline:
            time.sleep(0.05)
        assert uids() == ["rec-serve-0001"]
        age("rec-serve-0001")  # the next run, one interval later, takes it
        deadline = time.monotonic() + 10
        while uids() and time.monotonic() < deadline:
            time.sleep(0.05)
        assert uids() == []



def test_concurrent_retries_of_one_chunk_store_it_once(rec_backend_env):
    """Many requests for the same index at once (a sender retrying while its first try is still
    in flight; a second tab): identical bytes give one 201 and 200s; other bytes lose with 409, and
    the file on disk is always the stored chunk's."""
    from concurrent.futures import ThreadPoolExecutor

    from webeyetrack.server.routers.recordings import _Error, _store_chunk
    from webeyetrack.server.security import CurrentSession, hash_token

    e, study, h, sid = rec_backend_env
    uid = "rec-race-0001"
    e.client.post(BASE, json=start_body(uid), headers=h)
    me = CurrentSession(id=sid, study_id=study["id"], token_hash=hash_token(h["Authorization"][7:]))
    root = e.settings.recordings_dir

    def store(index, data):
        try:
            return _store_chunk(e.app.state.db, root, me, uid, index, data, sha(data))[1]
        except _Error as err:
            return err.status

    def race(index, contents):
        with ThreadPoolExecutor(len(contents)) as pool:
            return sorted(pool.map(lambda d: store(index, d), contents))

    assert race(0, [b"same bytes" * 1000] * 8) == [200] * 7 + [201]
    assert race(1, [bytes([k]) * 5000 for k in range(8)]) == [201] + [409] * 7  # one of eight contents wins
    with e.app.state.db.read() as s:
        rows = s.query(models.RecordingChunk).order_by(models.RecordingChunk.index).all()
        rec = s.query(models.Recording).one()
    assert [r.index for r in rows] == [0, 1] and rec.n_chunks == 2 and rec.bytes == 10_000 + 5000
    d = root / str(study["id"]) / str(sid) / uid
    assert sorted(p.name for p in d.iterdir()) == sorted(f"{r.index:06d}-{r.sha256}.chunk" for r in rows)
    assert sha((d / f"000001-{rows[1].sha256}.chunk").read_bytes()) == rows[1].sha256


def test_a_started_recording_resumes_after_the_consent_text_changed(rec_env):
    """The participant agreed to the text shown then; a later edit of the text does not strand
    the upload (the stored record keeps the text agreed to), but a new recording needs the new text."""
    e, study, h, sid = rec_env
    uid = "rec-edit-0001"
    assert e.client.post(BASE, json=start_body(uid), headers=h).status_code == 201
    put(e, h, uid, 0, b"first")
    new_text = CONSENT + " Updated."
    e.client.patch(f"/api/studies/{study['id']}", json={"recording": recording_on(e, consent_text=new_text)},
                   headers=e.auth)
    r = e.client.post(BASE, json=start_body(uid), headers=h)  # the reloaded page resumes
    assert r.status_code == 200 and r.json()["chunks"] == [0]
    assert e.client.post(BASE, json=start_body(uid, text=new_text), headers=h).status_code == 403
    assert e.client.post(BASE, json=start_body("rec-edit-0002"), headers=h).status_code == 403
    assert e.client.post(BASE, json=start_body("rec-edit-0002", text=new_text), headers=h).status_code == 201
    _upload(e, h, uid, [b"first"])
    consent = json.loads(_dataset(e, study["id"]).read(f"sub-{sid}/consent.json"))
    assert consent["text"] == CONSENT  # what this participant agreed to
