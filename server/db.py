"""Engine and session factory: SQLite (WAL) by default, PostgreSQL when the URL says so."""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterator
from pathlib import Path

from sqlalchemy import Connection, Engine, create_engine, event
from sqlalchemy.orm import Session, sessionmaker
from webeyetrack.server.settings import Settings


class Database:
    """One engine + session factory. ``write()`` serialises writers on SQLite (a single-writer
    database) so concurrent requests queue in the process instead of failing with "database is
    locked"; on PostgreSQL it is a plain transaction."""

    def __init__(self, url: str):
        self.url = url
        self.is_sqlite = url.startswith("sqlite")
        self.engine: Engine = _make_engine(url)
        self.sessionmaker = sessionmaker(self.engine, expire_on_commit=False)
        self._write_lock = threading.Lock() if self.is_sqlite else None

    @contextlib.contextmanager
    def write(self) -> Iterator[Session]:
        """A session whose transaction commits at the end of the block (rolls back on error)."""
        lock = self._write_lock or contextlib.nullcontext()
        with lock, self.sessionmaker() as session, session.begin():
            yield session

    @contextlib.contextmanager
    def write_connection(self) -> Iterator[Connection]:
        """Like :meth:`write` but a Core connection (the ingestion fast path)."""
        lock = self._write_lock or contextlib.nullcontext()
        with lock, self.engine.begin() as conn:
            yield conn

    @property
    def placeholder(self) -> str:
        """The DBAPI's positional parameter marker (sqlite3: ``?``, psycopg: ``%s``)."""
        return "?" if self.engine.dialect.paramstyle == "qmark" else "%s"

    def read(self) -> Session:
        return self.sessionmaker()

    def dispose(self) -> None:
        self.engine.dispose()


def _make_engine(url: str) -> Engine:
    if url.startswith("sqlite"):
        path = url.split("///", 1)[-1]
        if path and path != ":memory:":
            Path(path).parent.mkdir(parents=True, exist_ok=True)
        engine = create_engine(url, connect_args={"check_same_thread": False, "timeout": 30})

        @event.listens_for(engine, "connect")
        def _pragmas(dbapi_conn, _record):  # pragma: no cover - trivial
            cur = dbapi_conn.cursor()
            cur.execute("PRAGMA journal_mode=WAL")
            cur.execute("PRAGMA synchronous=NORMAL")
            cur.execute("PRAGMA foreign_keys=ON")
            cur.execute("PRAGMA busy_timeout=30000")
            cur.close()

        return engine
    return create_engine(url, pool_size=10, max_overflow=20, pool_pre_ping=True)


def database_from_settings(settings: Settings) -> Database:
    return Database(settings.sqlalchemy_url)
