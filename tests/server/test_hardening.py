"""Regression tests for defects found by bad-input and fault probes of the study server, and for
limits that must hold when several server processes share one database."""

from __future__ import annotations

import csv
import io
import re

import pytest
from fastapi.testclient import TestClient
from webeyetrack.server.app import create_app

from tests.server.conftest import batch, bearer

BIG_ID = "99999999999999999999999"


def _sessions(env, study_id: int) -> list[dict]:
    return env.client.get(f"/api/studies/{study_id}/sessions", headers=env.auth).json()


# ---------------------------------------------------------------- a finished session is read-only


def test_finished_session_accepts_no_more_writes(backend_env):
    env = backend_env
    study = env.study()
    tok = env.session(env.link(study["id"])["token"])
    h = bearer(tok)
    assert env.client.post("/api/participant/session/batches", json=batch(0), headers=h).status_code == 201
    assert env.client.post("/api/participant/session/finish", json={"status": "completed"}, headers=h).status_code == 204
    r = env.client.post("/api/participant/session/batches", json=batch(1), headers=h)
    assert r.status_code == 409 and "finished" in r.json()["detail"]
    # a retry of a batch stored before the finish is still acknowledged as a duplicate
    r = env.client.post("/api/participant/session/batches", json=batch(0), headers=h)
    assert r.status_code == 200 and r.json()["duplicate"] is True
    assert env.client.post("/api/participant/session/finish", json={"status": "aborted"}, headers=h).status_code == 409
    cal = {"points": [{"target_x": 0, "target_y": 0, "n_samples": 3}]}
    assert env.client.post("/api/participant/session/calibration", json=cal, headers=h).status_code == 409
    val = {"points": [{"target_x": 0, "target_y": 0, "samples": [{"t_ms": 1, "x": 0, "y": 0}]}]}
    assert env.client.post("/api/participant/session/validation", json=val, headers=h).status_code == 409
    (sess,) = _sessions(env, study["id"])
    assert sess["status"] == "completed" and sess["n_samples"] == 30 and sess["n_batches"] == 1


# ---------------------------------------------------------------- ids past the database's integers


def test_ids_past_the_integer_range_are_rejected_not_500(env):
    study = env.study()
    tok = env.session(env.link(study["id"])["token"])
    id_routes = [(path, method) for path, ops in env.app.openapi()["paths"].items()
                 for method in ops if re.search(r"\{\w+_id\}", path)]
    assert len(id_routes) >= 11
    for bad in (BIG_ID, str(2**63), str(2**31), "-1"):
        for path, method in id_routes:
            url = re.sub(r"\{(\w+)_id\}", bad, path).replace("{kind}", "timeline").replace("{fmt}", "csv")
            auth = bearer(tok) if path.startswith("/api/participant") else env.auth
            body = {} if method in ("post", "patch") else None
            r = env.client.request(method.upper(), url, headers=auth, json=body)
            assert r.status_code in (404, 422), (method, url, r.status_code, r.text[:200])


# ---------------------------------------------------------------- strict types


@pytest.mark.parametrize("payload", [
    {"seq": "1", "samples": [], "markers": []},
    {"seq": 1, "samples": [{"t_ms": 0, "x": True, "y": 0}], "markers": []},
    {"seq": 1, "samples": [{"t_ms": "5", "x": 0, "y": 0}], "markers": []},
    {"seq": 1.0, "samples": [], "markers": []},
    {"seq": 1, "samples": [], "markers": [{"t_ms": 0, "kind": "custom", "stimulus_id": "3"}]},
])
def test_wrong_json_types_are_not_coerced(env, payload):
    tok = env.session(env.link(env.study()["id"])["token"])
    r = env.client.post("/api/participant/session/batches", json=payload, headers=bearer(tok))
    assert r.status_code == 422, r.text


def test_integers_are_still_accepted_for_float_fields(env):
    tok = env.session(env.link(env.study()["id"])["token"])
    ok = {"seq": 0, "samples": [{"t_ms": 0, "x": 0, "y": 1, "confidence": 1}], "markers": []}
    assert env.client.post("/api/participant/session/batches", json=ok, headers=bearer(tok)).status_code == 201


# ---------------------------------------------------------------- chunked bodies


def _chunks(total: int, size: int = 64 * 1024):
    sent = 0
    while sent < total:
        n = min(size, total - sent)
        sent += n
        yield b" " * n


@pytest.mark.parametrize("path", ["/api/studies", "/api/participant/session/batches"])
def test_oversized_chunked_body_is_413(env, path):
    tok = env.session(env.link(env.study()["id"])["token"])
    auth = env.auth if path == "/api/studies" else bearer(tok)
    r = env.client.post(path, content=_chunks(3_000_000), headers={**auth, "Content-Type": "application/json"})
    assert r.status_code == 413, r.text


def test_small_chunked_body_is_accepted(env):
    body = b'{"name": "chunked", "consent_text": "ok"}'
    r = env.client.post("/api/studies", content=iter([body[:10], body[10:]]),
                        headers={**env.auth, "Content-Type": "application/json"})
    assert r.status_code == 201, r.text


# ---------------------------------------------------------------- CSV formula injection


def test_csv_export_neutralises_formulas(env):
    study = env.study()
    tok = env.session(env.link(study["id"])["token"])
    labels = ['=HYPERLINK("http://x")', "+1+2", "-3", "@SUM(A1)", "plain"]
    markers = [{"t_ms": i, "kind": "custom", "label": x} for i, x in enumerate(labels)]
    r = env.client.post("/api/participant/session/batches", json=batch(0, markers=markers), headers=bearer(tok))
    assert r.status_code == 201
    (sess,) = _sessions(env, study["id"])
    for url in (f"/api/sessions/{sess['id']}/export/csv?table=markers",
                f"/api/studies/{study['id']}/export/csv?table=markers"):
        rows = list(csv.DictReader(io.StringIO(env.client.get(url, headers=env.auth).text)))
        got = [r["label"] for r in rows]
        assert got == ["'" + x for x in labels[:-1]] + ["plain"], got


# ---------------------------------------------------------------- study pages' CSP, offline /docs


@pytest.mark.parametrize("url", ["/static/study/participant.html", "/static/study/researcher.html",
                                 "/study/", "/study/researcher"])
def test_study_pages_have_their_csp_at_every_url(env, url):
    r = env.client.get(url)
    assert r.status_code == 200
    assert "frame-ancestors 'none'" in r.headers.get("content-security-policy", "")
    assert r.headers.get("x-frame-options") == "DENY"


@pytest.mark.parametrize("url", ["/docs", "/redoc"])
def test_api_docs_load_nothing_from_elsewhere(env, url):
    r = env.client.get(url)
    if r.status_code == 404:
        return
    assert r.status_code == 200
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", r.text), r.text[:500]


def test_docs_page_lists_the_api(env):
    r = env.client.get("/docs")
    assert r.status_code == 200 and "/openapi.json" in r.text and "/api/participant/session/batches" in r.text


# ---------------------------------------------------------------- forwarded headers


def _start(client: TestClient, link_token: str, **headers):
    return client.post("/api/participant/sessions", headers=headers, json={
        "link_token": link_token, "consent": True, "screen": {"width_px": 1600, "height_px": 900}})


def _env_app(settings, **over):
    return create_app(settings.model_copy(update=over))


def test_spoofed_forwarded_for_does_not_change_the_rate_limit_key(env):
    app = _env_app(env.settings, session_create_burst=3, session_create_per_min=0.001)
    link = env.link(env.study()["id"], max_sessions=100)["token"]
    with TestClient(app, client=("192.0.2.7", 4000)) as c:
        codes = [_start(c, link, **{"X-Forwarded-For": f"198.51.100.{i}"}).status_code for i in range(6)]
    assert codes == [201, 201, 201, 429, 429, 429], codes


def test_forwarded_for_is_used_from_a_trusted_proxy(env):
    app = _env_app(env.settings, session_create_burst=2, session_create_per_min=0.001,
                   trusted_proxies=["10.0.0.0/8"])
    link = env.link(env.study()["id"], max_sessions=100)["token"]
    with TestClient(app, client=("10.1.2.3", 4000)) as proxy:
        # each participant behind the proxy has its own budget; a client-supplied prefix is ignored
        assert [_start(proxy, link, **{"X-Forwarded-For": f"1.1.1.1, 203.0.113.{i}"}).status_code
                for i in range(4)] == [201] * 4
        same = [_start(proxy, link, **{"X-Forwarded-For": f"{i}.9.9.9, 203.0.113.50"}).status_code for i in range(3)]
        assert same == [201, 201, 429], same
    with TestClient(app, client=("192.0.2.8", 4000)) as direct:  # not a proxy: its header is ignored
        assert [_start(direct, link, **{"X-Forwarded-For": f"203.0.113.{i}"}).status_code
                for i in range(60, 63)] == [201, 201, 429]


# ---------------------------------------------------------------- several server processes, one database


def test_rate_limits_hold_across_server_processes(backend_env):
    """Two apps on one database stand for two worker processes: the budget is shared."""
    env = backend_env
    assert env.settings.shared_rate_limits == (not env.app.state.db.is_sqlite)  # the default per backend
    link = env.link(env.study()["id"], max_sessions=100)["token"]
    tok = env.session(link)
    limits = {"session_create_burst": 3, "session_create_per_min": 0.001, "ingest_burst": 4,
              "ingest_rate_per_s": 0.001, "rate_limit_storage": "database"}
    a, b = _env_app(env.settings, **limits), _env_app(env.settings, **limits)
    with TestClient(a, client=("192.0.2.20", 1)) as ca, TestClient(b, client=("192.0.2.20", 2)) as cb:
        codes = [_start(c, link).status_code for c in (ca, cb, ca, cb, ca)]
        assert codes == [201, 201, 201, 429, 429], codes
        acks = [c.post("/api/participant/session/batches", json=batch(i), headers=bearer(tok)).status_code
                for i, c in enumerate((ca, cb, ca, cb, ca, cb))]
        assert acks == [201, 201, 201, 201, 429, 429], acks
    a.state.db.dispose()
    b.state.db.dispose()


def test_database_rate_limiter_refills_at_its_rate(env):
    from webeyetrack.server.security import DatabaseRateLimiter

    now = [1000.0]
    lim = DatabaseRateLimiter(env.app.state.db, "t", rate=2.0, burst=3, clock=lambda: now[0], prune_every=2)
    assert [lim.allow("k") for _ in range(4)] == [True, True, True, False]
    now[0] += 0.5  # one token back
    assert [lim.allow("k"), lim.allow("k")] == [True, False]
    assert lim.allow("other")  # keys are independent
    now[0] += 100  # long idle: a full burst again, not more
    assert [lim.allow("k") for _ in range(4)] == [True, True, True, False]
    assert not lim.allow("k", cost=4)  # more than a burst can never pass


def test_a_session_finished_through_one_process_is_closed_in_all(backend_env):
    env = backend_env
    tok = env.session(env.link(env.study()["id"])["token"])
    other = _env_app(env.settings)
    with TestClient(other) as c2:
        h = bearer(tok)
        assert env.client.post("/api/participant/session/batches", json=batch(0), headers=h).status_code == 201
        assert c2.post("/api/participant/session/finish", json={"status": "completed"}, headers=h).status_code == 204
        # env.app authenticated this token before (its cache holds it); the finish must still hold there
        assert env.client.post("/api/participant/session/batches", json=batch(1), headers=h).status_code == 409


def test_a_deleted_study_stops_its_sessions_in_every_process(backend_env):
    env = backend_env
    study = env.study()
    tok = env.session(env.link(study["id"])["token"])
    other = _env_app(env.settings)
    with TestClient(other) as c2:
        h = bearer(tok)
        assert c2.post("/api/participant/session/batches", json=batch(0), headers=h).status_code == 201
        assert env.client.delete(f"/api/studies/{study['id']}", headers=env.auth).status_code == 204
        r = c2.post("/api/participant/session/batches", json=batch(1), headers=h)
        assert r.status_code in (401, 410), r.text
        cal = {"points": [{"target_x": 0, "target_y": 0, "n_samples": 3}]}
        assert c2.post("/api/participant/session/calibration", json=cal, headers=h).status_code in (401, 410)
    other.state.db.dispose()
