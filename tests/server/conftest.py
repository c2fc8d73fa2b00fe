"""Fixtures of the study-server tests: a throwaway PostgreSQL, per-test databases on both
backends, an app + client, and a researcher token."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient
from webeyetrack.server.app import create_app
from webeyetrack.server.cli import create_researcher
from webeyetrack.server.pgtemp import create_database, pg_bindir, throwaway_postgres
from webeyetrack.server.settings import Settings


@pytest.fixture(scope="session")
def pg_server():
    """A throwaway PostgreSQL cluster (see ``webeyetrack.server.pgtemp``); skipped ONLY when the
    PostgreSQL binaries are not installed."""
    if pg_bindir() is None:
        pytest.skip("PostgreSQL binaries (initdb, pg_ctl) not installed: apt-get install postgresql")
    with throwaway_postgres() as url:
        yield url


@pytest.fixture(params=["sqlite", "postgresql"])
def backend_settings(request, tmp_path) -> Settings:
    """Settings for a fresh, empty database on each backend."""
    if request.param == "sqlite":
        return Settings(data_dir=tmp_path)
    base = request.getfixturevalue("pg_server")
    return Settings(data_dir=tmp_path, database_url=create_database(base, "wet_test"))


@pytest.fixture
def sqlite_settings(tmp_path) -> Settings:
    return Settings(data_dir=tmp_path)


class Env:
    """An app with its TestClient and a researcher token."""

    def __init__(self, settings: Settings):
        self.settings = settings
        self.app = create_app(settings)
        self.client = TestClient(self.app)
        self.token = create_researcher(self.app.state.db, "alice")
        self.auth = {"Authorization": f"Bearer {self.token}"}

    def study(self, **body) -> dict:
        r = self.client.post("/api/studies", json={"name": "Study A", "consent_text": "I agree", **body},
                             headers=self.auth)
        assert r.status_code == 201, r.text
        return r.json()

    def link(self, study_id: int, **body) -> dict:
        r = self.client.post(f"/api/studies/{study_id}/links", json=body, headers=self.auth)
        assert r.status_code == 201, r.text
        return r.json()[0]

    def session(self, link_token: str, **screen) -> str:
        r = self.client.post("/api/participant/sessions", json={
            "link_token": link_token, "consent": True, "device": {"user_agent": "pytest"},
            "screen": {"width_px": 1600, "height_px": 900, **screen}})
        assert r.status_code == 201, r.text
        return r.json()["session_token"]


@pytest.fixture
def env(sqlite_settings):
    e = Env(sqlite_settings)
    yield e
    e.client.close()
    e.app.state.db.dispose()


@pytest.fixture
def backend_env(backend_settings):
    e = Env(backend_settings)
    yield e
    e.client.close()
    e.app.state.db.dispose()


def bearer(token: str) -> dict:
    return {"Authorization": f"Bearer {token}"}


def batch(seq: int, n: int = 30, t0: float | None = None, markers=None) -> dict:
    t0 = seq * 1000.0 if t0 is None else t0
    return {"seq": seq, "samples": [{"t_ms": t0 + i * 1000.0 / 30, "x": 0.01 * i - 0.1, "y": 0.05,
                                     "state": "ok", "confidence": 0.9} for i in range(n)],
            "markers": markers or []}
