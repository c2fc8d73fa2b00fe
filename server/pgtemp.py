"""A throwaway PostgreSQL cluster for tests and benchmarks: ``initdb`` into a temp dir, ``pg_ctl
start`` on a free 127.0.0.1 port, removed afterwards. As root it runs as the ``postgres`` OS user
(initdb refuses root) through ``runuser``."""

from __future__ import annotations

import contextlib
import itertools
import os
import pwd
import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from pathlib import Path

from webeyetrack.server.loadsim import free_port


class PostgresMissing(RuntimeError):
    pass


def pg_bindir() -> Path | None:
    for cand in sorted(Path("/usr/lib/postgresql").glob("*/bin"), reverse=True):
        if (cand / "initdb").exists() and (cand / "pg_ctl").exists():
            return cand
    found = shutil.which("initdb")
    return Path(found).parent if found and shutil.which("pg_ctl") else None


@contextlib.contextmanager
def throwaway_postgres() -> Iterator[str]:
    """Yield ``postgresql://postgres@127.0.0.1:PORT`` (append ``/dbname``); trust auth, fsync off."""
    bindir = pg_bindir()
    if bindir is None:
        raise PostgresMissing("PostgreSQL binaries (initdb, pg_ctl) not installed: apt-get install postgresql")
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
    try:
        subprocess.run(prefix + [str(bindir / "initdb"), "-D", str(datadir), "-A", "trust", "-U", "postgres",
                                 "--no-sync", "-E", "UTF8"], **run)
        opts = (f"-p {port} -k {sockdir} -c listen_addresses=127.0.0.1 -c fsync=off -c full_page_writes=off "
                "-c max_connections=300")
        subprocess.run(prefix + [str(bindir / "pg_ctl"), "-D", str(datadir), "-o", opts, "-l", str(root / "log"),
                                 "-w", "start"], **run)
        yield f"postgresql://postgres@127.0.0.1:{port}"
    finally:
        if (datadir / "postmaster.pid").exists():
            subprocess.run(prefix + [str(bindir / "pg_ctl"), "-D", str(datadir), "-m", "immediate", "stop"],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        shutil.rmtree(root, ignore_errors=True)


_counter = itertools.count()


def create_database(base_url: str, prefix: str = "wet") -> str:
    """Create a fresh database on the cluster; return its URL."""
    import psycopg

    name = f"{prefix}_{os.getpid()}_{next(_counter)}"
    with psycopg.connect(base_url + "/postgres", autocommit=True) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    return f"{base_url}/{name}"
