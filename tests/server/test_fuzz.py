"""Schemathesis fuzz of the OpenAPI document: no request, however malformed, may get a 5xx.

Bounded: a few derandomised examples per operation (the whole file runs in well under 60 s).
Requests carry a valid token of the right kind so that the fuzz reaches past authentication."""

from __future__ import annotations

import atexit
import shutil
import tempfile
from pathlib import Path

import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, settings
from schemathesis.checks import not_a_server_error
from webeyetrack.server.app import create_app
from webeyetrack.server.cli import create_researcher
from webeyetrack.server.settings import Settings

_dir = Path(tempfile.mkdtemp(prefix="wet-fuzz-"))
atexit.register(shutil.rmtree, _dir, True)
app = create_app(Settings(data_dir=_dir))
RESEARCHER = create_researcher(app.state.db, "fuzzer")
with TestClient(app) as _c:
    _h = {"Authorization": f"Bearer {RESEARCHER}"}
    _study = _c.post("/api/studies", json={"name": "fuzz"}, headers=_h).json()
    _link = _c.post(f"/api/studies/{_study['id']}/links", json={"max_sessions": 1000}, headers=_h).json()[0]
    _c.post(f"/api/studies/{_study['id']}/stimuli", json={"name": "u", "url": "https://example.org/x.png"},
            headers=_h)
    SESSION = _c.post("/api/participant/sessions", json={
        "link_token": _link["token"], "consent": True, "screen": {"width_px": 1000, "height_px": 800}}).json()[
        "session_token"]
    _c.post("/api/participant/session/batches", json={"seq": 0, "samples": [{"t_ms": 0, "x": 0, "y": 0}]},
            headers={"Authorization": f"Bearer {SESSION}"})

schema = schemathesis.openapi.from_asgi("/openapi.json", app)


@schema.parametrize()
@settings(max_examples=6, deadline=None, derandomize=True, database=None,
          suppress_health_check=list(HealthCheck))
def test_no_server_errors(case):
    token = SESSION if case.path.startswith("/api/participant") else RESEARCHER
    headers = dict(case.headers or {})
    headers.setdefault("Authorization", f"Bearer {token}")
    case.headers = headers
    response = case.call()
    case.validate_response(response, checks=[not_a_server_error])
    assert response.status_code < 500, (case.method, case.path, response.status_code, response.text[:300])
