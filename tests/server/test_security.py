"""Auth, isolation between sessions and researchers, and input limits."""

from __future__ import annotations

import re

import pytest
from sqlalchemy import text
from webeyetrack.server.cli import create_researcher
from webeyetrack.server.settings import Settings

from tests.server.conftest import batch, bearer

RESEARCHER_ROUTES = [
    ("GET", "/api/researchers/me"), ("GET", "/api/studies"), ("POST", "/api/studies"),
    ("GET", "/api/studies/{study}"), ("PATCH", "/api/studies/{study}"), ("DELETE", "/api/studies/{study}"),
    ("POST", "/api/studies/{study}/stimuli"), ("POST", "/api/studies/{study}/stimuli/upload"),
    ("POST", "/api/studies/{study}/links"), ("GET", "/api/studies/{study}/links"),
    ("GET", "/api/studies/{study}/sessions"), ("GET", "/api/sessions/{session}"),
    ("GET", "/api/sessions/{session}/report"), ("GET", "/api/sessions/{session}/plots/timeline.png"),
    ("GET", "/api/sessions/{session}/export/csv"), ("GET", "/api/studies/{study}/export/bids"),
    ("DELETE", "/api/sessions/{session}"), ("GET", "/api/studies/{study}/dashboard"),
    ("GET", "/api/studies/{study}/plots/heatmap.png"), ("GET", "/api/studies/{study}/withdrawals"),
    ("GET", "/api/studies/{study}/recordings"), ("DELETE", "/api/sessions/{session}/recordings"),
    ("GET", "/api/studies/{study}/recording-deletions"), ("GET", "/api/studies/{study}/export/dataset"),
]


@pytest.fixture
def recorded(env):
    study = env.study()
    link = env.link(study["id"], max_sessions=2)
    tok_a, tok_b = env.session(link["token"]), env.session(link["token"])
    env.client.post("/api/participant/session/batches", json=batch(0), headers=bearer(tok_a))
    sessions = env.client.get(f"/api/studies/{study['id']}/sessions", headers=env.auth).json()
    return study, tok_a, tok_b, sessions


def test_every_researcher_route_is_in_the_list(env):
    """Keeps RESEARCHER_ROUTES complete: every non-participant API route needs researcher auth."""
    listed = {(m, re.sub(r"\{[^}]+\}", "{}", p)) for m, p in RESEARCHER_ROUTES}
    for path, ops in env.app.openapi()["paths"].items():
        if path.startswith(("/api/participant", "/api/health")):
            continue
        for method in ops:
            norm = re.sub(r"\{[^}]+\}", "{}", path.replace("{kind}.png", "timeline.png")
                          .replace("{fmt}", "csv" if "sessions" in path else "bids"))
            for m, p in listed:
                if m == method.upper() and re.sub(r"\{\}", "{}", p) == norm:
                    break
            else:
                # routes covered by a sibling in the list (same dependency) are accepted explicitly
                assert (method.upper(), path) in {
                    ("GET", "/api/studies/{study_id}/stimuli/{stimulus_id}/image"),
                    ("DELETE", "/api/studies/{study_id}/stimuli/{stimulus_id}"),
                    ("DELETE", "/api/studies/{study_id}/links/{link_id}"),
                    ("GET", "/api/studies/{study_id}/export/{fmt}"),
                    ("GET", "/api/sessions/{session_id}/export/{fmt}"),
                    ("GET", "/api/sessions/{session_id}/plots/{kind}.png"),
                }, f"{method} {path} not covered by the auth test"


@pytest.mark.parametrize("method,path", RESEARCHER_ROUTES)
def test_researcher_routes_reject_missing_and_wrong_credentials(env, recorded, method, path):
    study, tok_a, _, sessions = recorded
    url = path.format(study=study["id"], session=sessions[0]["id"])
    wrong = [None, "Bearer wet_r_not-a-real-token", f"Bearer {tok_a}", f"Basic {env.token}", "Bearer "]
    for header in wrong:
        headers = {"Authorization": header} if header else {}
        r = env.client.request(method, url, headers=headers, json={} if method in ("POST", "PATCH") else None)
        assert r.status_code == 401, (header, r.status_code, r.text)
        assert r.headers.get("www-authenticate") == "Bearer"


def test_researchers_cannot_see_each_others_studies(env, recorded):
    study, _, _, sessions = recorded
    other = bearer(create_researcher(env.app.state.db, "bob"))
    assert env.client.get("/api/studies", headers=other).json() == []
    for url in (f"/api/studies/{study['id']}", f"/api/studies/{study['id']}/sessions",
                f"/api/sessions/{sessions[0]['id']}/report", f"/api/sessions/{sessions[0]['id']}/export/csv",
                f"/api/studies/{study['id']}/export/parquet"):
        assert env.client.get(url, headers=other).status_code == 404
    assert env.client.post(f"/api/studies/{study['id']}/links", json={}, headers=other).status_code == 404


def test_revoked_researcher_is_rejected(env):
    from webeyetrack.server.cli import _revoke

    class Args:
        data_dir = str(env.settings.data_dir)
        database_url = None
        name = "alice"

    assert env.client.get("/api/studies", headers=env.auth).status_code == 200
    _revoke(Args())
    assert env.client.get("/api/studies", headers=env.auth).status_code == 401


def test_participant_token_only_appends_to_its_own_session(env, recorded):
    study, tok_a, tok_b, sessions = recorded
    # B uploads the same seq as A: it lands in B's session, A's data is untouched
    r = env.client.post("/api/participant/session/batches", json=batch(0, n=3), headers=bearer(tok_b))
    assert r.status_code == 201 and r.json()["duplicate"] is False
    counts = {s["id"]: s["n_samples"] for s in env.client.get(
        f"/api/studies/{study['id']}/sessions", headers=env.auth).json()}
    assert sorted(counts.values()) == [3, 30]
    # a participant token reads nothing: every researcher read is 401
    for url in (f"/api/studies/{study['id']}/sessions", f"/api/sessions/{sessions[0]['id']}",
                f"/api/sessions/{sessions[0]['id']}/export/csv", f"/api/sessions/{sessions[1]['id']}/report"):
        assert env.client.get(url, headers=bearer(tok_b)).status_code == 401
    # the participant API has no route that addresses another session or reads stored gaze
    for path, ops in env.app.openapi()["paths"].items():
        if path.startswith("/api/participant"):
            assert "session_id" not in path
            # besides POSTs: an image stimulus of its study, and its own recording's chunk PUTs and
            # upload state (which chunk indices are stored; never the video)
            assert set(ops) <= {"post"} or (path, tuple(sorted(ops))) in {
                ("/api/participant/stimuli/{stimulus_id}/image", ("get",)),
                ("/api/participant/session/recordings/{uid}/chunks/{index}", ("put",)),
                ("/api/participant/session/recordings/{uid}", ("get",))}, path
    # link tokens and researcher tokens are not session tokens
    link = env.link(study["id"])
    for tok in (link["token"], env.token, "wet_s_forged"):
        assert env.client.post("/api/participant/session/batches", json=batch(1), headers=bearer(tok)).status_code == 401


def test_participant_cannot_fetch_stimuli_of_another_study(env, tmp_path):
    import io

    from PIL import Image

    buf = io.BytesIO()
    Image.new("RGB", (40, 30), "red").save(buf, "PNG")
    s1, s2 = env.study(name="one"), env.study(name="two")
    up = env.client.post(f"/api/studies/{s2['id']}/stimuli/upload", headers=env.auth,
                         files={"image": ("x.png", buf.getvalue(), "image/png")}, data={"name": "red"})
    assert up.status_code == 201, up.text
    stim = up.json()
    assert (stim["width_px"], stim["height_px"]) == (40, 30)
    tok1 = env.session(env.link(s1["id"])["token"])
    tok2 = env.session(env.link(s2["id"])["token"])
    url = f"/api/participant/stimuli/{stim['id']}/image"
    assert env.client.get(url, headers=bearer(tok1)).status_code == 404
    r = env.client.get(url, headers=bearer(tok2))
    assert r.status_code == 200 and r.headers["content-type"] == "image/png"


def test_links_are_unguessable_single_use_and_hashed(env):
    study = env.study()
    links = env.client.post(f"/api/studies/{study['id']}/links", json={"count": 3}, headers=env.auth).json()
    tokens = [x["token"] for x in links]
    assert len(set(tokens)) == 3 and all(len(t) >= 40 for t in tokens)
    assert all(x["url"].endswith("/study/#" + x["token"]) for x in links)  # token in the fragment only
    env.session(tokens[0])
    r = env.client.post("/api/participant/sessions", json={"link_token": tokens[0], "consent": True,
                                                           "screen": {"width_px": 800, "height_px": 600}})
    assert r.status_code == 409
    r = env.client.post("/api/participant/sessions", json={"link_token": tokens[1], "consent": False,
                                                           "screen": {"width_px": 800, "height_px": 600}})
    assert r.status_code == 422  # no session without consent
    env.client.delete(f"/api/studies/{study['id']}/links/{links[2]['id']}", headers=env.auth)
    assert env.client.post("/api/participant/study", json={"link_token": tokens[2]}).status_code == 404
    db_bytes = b"".join(p.read_bytes() for p in env.settings.data_dir.glob("webeyetrack.sqlite3*"))
    for secret in tokens + [env.token]:
        assert secret.encode() not in db_bytes
    with env.app.state.db.engine.connect() as c:
        assert c.execute(text("SELECT count(*) FROM participant_links")).scalar() == 3


def test_strict_validation_and_size_limits(env, recorded):
    _, tok_a, _, _ = recorded
    h = bearer(tok_a)
    post = env.client.post
    url = "/api/participant/session/batches"
    assert post(url, json={**batch(1), "extra": 1}, headers=h).status_code == 422
    bad = batch(1)
    bad["samples"][0]["x"] = 50.0
    assert post(url, json=bad, headers=h).status_code == 422
    assert post(url, content=b'{"seq": 1, "samples": [{"t_ms": NaN}]}', headers={**h, "content-type":
                "application/json"}).status_code == 422
    assert post(url, json=batch(1, n=1001), headers=h).status_code == 422
    big = b'{"seq": 1, "samples": [' + b" " * 2_100_000 + b"]}"
    r = post(url, content=big, headers={**h, "content-type": "application/json"})
    assert r.status_code == 413


def test_rate_limit_answers_429(tmp_path):
    from tests.server.conftest import Env

    e = Env(Settings(data_dir=tmp_path, ingest_rate_per_s=1, ingest_burst=3))
    tok = e.session(e.link(e.study()["id"])["token"])
    codes = [e.client.post("/api/participant/session/batches", json=batch(i), headers=bearer(tok)).status_code
             for i in range(6)]
    assert codes[:3] == [201, 201, 201] and 429 in codes[3:]
    e.app.state.db.dispose()


def test_cors_locked_to_own_origin_by_default(env, tmp_path):
    pre = {"Origin": "https://evil.example", "Access-Control-Request-Method": "POST"}
    r = env.client.options("/api/participant/session/batches", headers=pre)
    assert "access-control-allow-origin" not in r.headers
    r = env.client.get("/api/health", headers={"Origin": "https://evil.example"})
    assert "access-control-allow-origin" not in r.headers
    assert r.headers["x-content-type-options"] == "nosniff"

    from tests.server.conftest import Env

    e = Env(Settings(data_dir=tmp_path / "b", cors_origins=["https://lab.example"]))
    r = e.client.get("/api/health", headers={"Origin": "https://lab.example"})
    assert r.headers["access-control-allow-origin"] == "https://lab.example"
    r = e.client.get("/api/health", headers={"Origin": "https://evil.example"})
    assert "access-control-allow-origin" not in r.headers
    e.app.state.db.dispose()


def test_no_secrets_in_logs(tmp_path, caplog):
    import logging

    from tests.server.conftest import Env

    caplog.set_level(logging.DEBUG)
    e = Env(Settings(data_dir=tmp_path))
    link = e.link(e.study()["id"])
    tok = e.session(link["token"])
    e.client.post("/api/participant/session/batches", json=batch(0), headers=bearer(tok))
    text_ = caplog.text
    for secret in (e.token, link["token"], tok):
        assert secret not in text_
    e.app.state.db.dispose()


def test_deleting_a_study_revokes_its_session_tokens(backend_env):
    e = backend_env
    study = e.study()
    tok = e.session(e.link(study["id"])["token"])
    assert e.client.post("/api/participant/session/batches", json=batch(0), headers=bearer(tok)).status_code == 201
    assert e.client.delete(f"/api/studies/{study['id']}", headers=e.auth).status_code == 204
    assert e.client.post("/api/participant/session/batches", json=batch(1), headers=bearer(tok)).status_code == 401
    with e.app.state.db.engine.connect() as c:
        assert c.execute(text("SELECT count(*) FROM gaze_samples")).scalar() == 0


def test_session_deleted_behind_the_cache_answers_410(env):
    study = env.study()
    tok = env.session(env.link(study["id"])["token"])
    assert env.client.post("/api/participant/session/batches", json=batch(0), headers=bearer(tok)).status_code == 201
    with env.app.state.db.engine.begin() as c:  # e.g. deleted by another server process
        c.execute(text("DELETE FROM sessions"))
    r = env.client.post("/api/participant/session/batches", json=batch(1), headers=bearer(tok))
    assert r.status_code == 410
    assert env.client.post("/api/participant/session/batches", json=batch(2), headers=bearer(tok)).status_code == 401


def _isolation(r) -> tuple[str | None, str | None]:
    return r.headers.get("cross-origin-opener-policy"), r.headers.get("cross-origin-embedder-policy")


ISOLATED = ("same-origin", "require-corp")


def test_cross_origin_isolation_auto_covers_every_response_but_a_participant_page_that_did_not_ask(env, tmp_path):
    from tests.server.conftest import Env

    assert env.settings.cross_origin_isolation == "auto"  # the default
    for path in ("/api/health", "/", "/no/such/page", "/study/researcher", "/study/?isolate=1",
                 "/static/study/participant.html?isolate=1"):
        r = env.client.get(path)
        assert _isolation(r) == ISOLATED, path
        assert r.headers["cross-origin-resource-policy"] == "cross-origin", path
        assert r.headers["x-content-type-options"] == "nosniff", path
    r = env.client.post("/api/participant/sessions", json={"link_token": "nope"})  # errors carry them too
    assert r.status_code == 422 and _isolation(r) == ISOLATED
    # the participant page stays out unless it asks: a URL stimulus from elsewhere would be blocked
    for path in ("/study/", "/study/?isolate=0", "/static/study/participant.html"):
        r = env.client.get(path)
        assert r.status_code == 200 and _isolation(r) == ("unsafe-none", "unsafe-none"), path

    on = Env(Settings(data_dir=tmp_path / "on", cross_origin_isolation="on"))
    for path in ("/api/health", "/", "/study/", "/static/study/participant.html"):
        assert _isolation(on.client.get(path)) == ISOLATED, path
    on.app.state.db.dispose()
    off = Env(Settings(data_dir=tmp_path / "off", cross_origin_isolation="off"))
    for path in ("/api/health", "/", "/study/", "/study/?isolate=1"):
        r = off.client.get(path)
        assert _isolation(r) == (None, None) and "cross-origin-resource-policy" not in r.headers, path
    off.app.state.db.dispose()


def test_the_participant_page_is_told_to_isolate_only_when_every_stimulus_is_served_here(env, tmp_path):
    import io

    from PIL import Image

    from tests.server.conftest import Env

    def isolated_page(e, token):
        r = e.client.post("/api/participant/study", json={"link_token": token})
        assert r.status_code == 200, r.text
        return r.json()["isolated_page"]

    study = env.study()
    token = env.link(study["id"])["token"]
    assert isolated_page(env, token) is True  # no stimuli
    buf = io.BytesIO()
    Image.new("RGB", (32, 24), "red").save(buf, "PNG")
    r = env.client.post(f"/api/studies/{study['id']}/stimuli/upload", data={"name": "img"},
                        files={"image": ("a.png", buf.getvalue(), "image/png")}, headers=env.auth)
    assert r.status_code == 201, r.text
    assert isolated_page(env, token) is True  # an uploaded image is fetched from our API
    r = env.client.post(f"/api/studies/{study['id']}/stimuli", json={"name": "site", "url": "https://example.org/"},
                        headers=env.auth)
    assert r.status_code == 201, r.text
    assert isolated_page(env, token) is False  # COEP would block it
    # the session answer says the same
    r = env.client.post("/api/participant/sessions", json={
        "link_token": token, "consent": True, "device": {"user_agent": "pytest"},
        "screen": {"width_px": 1600, "height_px": 900}})
    assert r.status_code == 201 and r.json()["study"]["isolated_page"] is False

    off = Env(Settings(data_dir=tmp_path / "off", cross_origin_isolation="off"))
    s2 = off.study()
    assert isolated_page(off, off.link(s2["id"])["token"]) is False  # the server would not isolate it
    off.app.state.db.dispose()


def test_serve_flag_sets_cross_origin_isolation(monkeypatch):
    import argparse

    from webeyetrack.commands import serve

    parser = argparse.ArgumentParser()
    serve.register(parser.add_subparsers())
    assert parser.parse_args(["serve", "--cross-origin-isolation"]).cross_origin_isolation == "on"
    assert parser.parse_args(["serve", "--cross-origin-isolation", "auto"]).cross_origin_isolation == "auto"
    assert parser.parse_args(["serve", "--no-cross-origin-isolation"]).cross_origin_isolation == "off"
    assert parser.parse_args(["serve"]).cross_origin_isolation is None  # the setting's default: auto
    with pytest.raises(SystemExit):
        parser.parse_args(["serve", "--cross-origin-isolation", "maybe"])
    assert Settings().cross_origin_isolation == "auto"
    for word, mode in (("1", "on"), ("true", "on"), ("0", "off"), ("off", "off"), ("auto", "auto")):
        monkeypatch.setenv("WEBEYETRACK_CROSS_ORIGIN_ISOLATION", word)
        assert Settings().cross_origin_isolation == mode, word
    monkeypatch.setenv("WEBEYETRACK_CROSS_ORIGIN_ISOLATION", "maybe")
    with pytest.raises(ValueError, match="auto"):
        Settings()
