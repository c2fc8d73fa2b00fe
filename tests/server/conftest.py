"""Fixtures of the study-server tests: a throwaway PostgreSQL, per-test databases on both
backends, an app + client, and a researcher token."""

from __future__ import annotations

import itertools
import os
import pwd
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from webeyetrack.server.app import create_app
from webeyetrack.server.cli import create_researcher
from webeyetrack.server.loadsim import free_port
from webeyetrack.server.settings import Settings


def _pg_bin() -> Path | None:
    for cand in sorted(Path("/usr/lib/postgresql").glob("*/bin"), reverse=True):
        if (cand / "initdb").exists() and (cand / "pg_ctl").exists():
            return cand
    found = shutil.which("initdb")
    return Path(found).parent if found and shutil.which("pg_ctl") else None


@pytest.fixture(scope="session")
def pg_server():
    """A PostgreSQL cluster in a temp dir on a free 127.0.0.1 port; yields an admin URL base.

    Run as the ``postgres`` OS user when the tests run as root (initdb refuses root)."""
    bindir = _pg_bin()
    if bindir is None:
        pytest.skip("PostgreSQL binaries (initdb, pg_ctl) not installed: apt-get install postgresql")
    root = Path(tempfile.mkdtemp(prefix="wet-pg-"))
    datadir, sockdir = root / "data", root / "sock"
    sockdir.mkdir()
    prefix: list[str] = []
    if os.geteuid() == 0:
        pw = pwd.getpwnam("postgres")
        for p in (root, sockdir):
            os.chown(p, pw.pw_uid, pw.pw_gid)
        prefix = ["runuser", "-u", "postgres", "--"]
    port = free_port()
    run = {"check": True, "stdout": subprocess.PIPE, "stderr": subprocess.STDOUT, "timeout": 60}
    subprocess.run(prefix + [str(bindir / "initdb"), "-D", str(datadir), "-A", "trust", "-U", "postgres",
                             "--no-sync", "-E", "UTF8"], **run)
    opts = f"-p {port} -k {sockdir} -c listen_addresses=127.0.0.1 -c fsync=off -c full_page_writes=off"
    subprocess.run(prefix + [str(bindir / "pg_ctl"), "-D", str(datadir), "-o", opts, "-l",
                             str(root / "log"), "-w", "start"], **run)
    try:
        yield f"postgresql://postgres@127.0.0.1:{port}"
    finally:
        subprocess.run(prefix + [str(bindir / "pg_ctl"), "-D", str(datadir), "-m", "immediate", "stop"],
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        shutil.rmtree(root, ignore_errors=True)


_db_counter = itertools.count()


def _new_pg_database(base: str) -> str:
    import psycopg

    name = f"wet_test_{os.getpid()}_{next(_db_counter)}"
    with psycopg.connect(base + "/postgres", autocommit=True) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    return f"{base}/{name}"


@pytest.fixture(params=["sqlite", "postgresql"])
def backend_settings(request, tmp_path) -> Settings:
    """Settings for a fresh, empty database on each backend."""
    if request.param == "sqlite":
        return Settings(data_dir=tmp_path)
    base = request.getfixturevalue("pg_server")
    return Settings(data_dir=tmp_path, database_url=_new_pg_database(base))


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
                                     "state": "open", "confidence": 0.9} for i in range(n)],
            "markers": markers or []}
