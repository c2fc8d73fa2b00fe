"""Tokens, authentication dependencies, rate limits and request-size limits.

* Researcher tokens (``wet_r_...``) and participant session tokens (``wet_s_...``) and link tokens
  (``wet_l_...``) come from :func:`secrets.token_urlsafe` (256 bits) and are stored only as their
  SHA-256 hash. Each is sent as ``Authorization: Bearer <token>``; the prefix keeps a token of
  one kind from ever authenticating as another.
* A session token only lets its holder append to its own session (see ``routers/participant.py``).
* Tokens never appear in URLs the server receives (participant links carry theirs in the
  ``#fragment``), so access logs hold no secrets.
* Rate limits live in the database when several server processes share it
  (:class:`DatabaseRateLimiter`), in process memory otherwise (:class:`RateLimiter`). The client
  address they key on is the TCP peer's; ``X-Forwarded-For`` counts only when that peer is one of
  the configured ``trusted_proxies`` (:func:`client_address`).
"""

from __future__ import annotations

import hashlib
import ipaddress
import itertools
import re
import secrets
import threading
import time
from dataclasses import dataclass

from fastapi import Depends, HTTPException, Request, status
from fastapi.concurrency import run_in_threadpool
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy import delete, select, text
from starlette.types import ASGIApp, Receive, Scope, Send
from webeyetrack.server import models

RESEARCHER_PREFIX = "wet_r_"
SESSION_PREFIX = "wet_s_"
LINK_PREFIX = "wet_l_"

_bearer = HTTPBearer(auto_error=False)


def new_token(prefix: str) -> str:
    return prefix + secrets.token_urlsafe(32)


def hash_token(token: str) -> str:
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def _unauthorized(detail: str) -> HTTPException:
    return HTTPException(status.HTTP_401_UNAUTHORIZED, detail, headers={"WWW-Authenticate": "Bearer"})


def _bearer_token(creds: HTTPAuthorizationCredentials | None, prefix: str, what: str) -> str:
    if creds is None or creds.scheme.lower() != "bearer" or not creds.credentials:
        raise _unauthorized(f"missing {what} token (Authorization: Bearer ...)")
    token = creds.credentials
    if not token.startswith(prefix) or len(token) > 200:
        raise _unauthorized(f"invalid {what} token")
    return token


@dataclass(frozen=True)
class CurrentResearcher:
    id: int
    name: str


def require_researcher(
    request: Request, creds: HTTPAuthorizationCredentials | None = Depends(_bearer)
) -> CurrentResearcher:
    token = _bearer_token(creds, RESEARCHER_PREFIX, "researcher")
    db = request.app.state.db
    with db.read() as s:
        row = s.execute(
            select(models.Researcher.id, models.Researcher.name, models.Researcher.active).where(
                models.Researcher.token_hash == hash_token(token)
            )
        ).first()
    if row is None or not row.active:
        raise _unauthorized("invalid researcher token")
    return CurrentResearcher(id=row.id, name=row.name)


@dataclass(frozen=True)
class CurrentSession:
    """Who a session token belongs to. Only facts that never change for a token: whether the
    session is still open (not finished, not deleted) is checked by every write in its own
    transaction, so a cached entry is right in every server process."""

    id: int
    study_id: int
    token_hash: str


async def require_session(
    request: Request, creds: HTTPAuthorizationCredentials | None = Depends(_bearer)
) -> CurrentSession:
    token = _bearer_token(creds, SESSION_PREFIX, "session")
    th = hash_token(token)
    limiter: RateLimiter | DatabaseRateLimiter = request.app.state.ingest_limiter
    allowed = await run_in_threadpool(limiter.allow, th) if limiter.blocking else limiter.allow(th)
    if not allowed:
        raise HTTPException(status.HTTP_429_TOO_MANY_REQUESTS, "too many requests", headers={"Retry-After": "1"})
    cache: SessionCache = request.app.state.session_cache
    cached = cache.get(th)
    if cached is not None:
        return cached
    row = await run_in_threadpool(_session_row, request.app.state.db, th)
    if row is None:
        raise _unauthorized("invalid session token")
    current = CurrentSession(id=row.id, study_id=row.study_id, token_hash=th)
    cache.put(th, current)
    return current


def _session_row(db, token_hash: str):
    with db.read() as s:
        return s.execute(
            select(models.StudySession.id, models.StudySession.study_id).where(
                models.StudySession.token_hash == token_hash
            )
        ).first()


def client_address(request: Request, trusted_proxies: list[str]) -> str:
    """The address a request comes from, for rate limits and logs.

    The TCP peer, unless the peer is a trusted proxy: then the right-most ``X-Forwarded-For``
    entry that is not itself a trusted proxy (entries further left were written by the client and
    prove nothing)."""
    peer = request.client.host if request.client else "unknown"
    networks = _networks(tuple(trusted_proxies))
    if not networks or not _is_trusted(peer, networks):
        return peer
    hops = [h.strip() for v in request.headers.getlist("x-forwarded-for") for h in v.split(",") if h.strip()]
    for hop in reversed(hops):
        if not _is_trusted(hop, networks):
            return hop[:64]
    return hops[0][:64] if hops else peer


_NETWORK_CACHE: dict[tuple[str, ...], tuple] = {}


def _networks(items: tuple[str, ...]) -> tuple:
    if items not in _NETWORK_CACHE:
        _NETWORK_CACHE[items] = tuple(ipaddress.ip_network(x, strict=False) for x in items)
    return _NETWORK_CACHE[items]


def _is_trusted(address: str, networks) -> bool:
    try:
        ip = ipaddress.ip_address(address)
    except ValueError:
        return False
    return any(ip in n for n in networks)


class SessionCache:
    """Small in-process cache of authenticated sessions (saves one query per upload). Its entries
    never go stale (see :class:`CurrentSession`); dropping them only frees memory."""

    def __init__(self, max_items: int = 10_000):
        self._items: dict[str, CurrentSession] = {}
        self._lock = threading.Lock()
        self.max_items = max_items

    def get(self, key: str) -> CurrentSession | None:
        with self._lock:
            return self._items.get(key)

    def put(self, key: str, value: CurrentSession) -> None:
        with self._lock:
            if len(self._items) >= self.max_items:
                self._items.clear()
            self._items[key] = value

    def clear(self) -> None:
        with self._lock:
            self._items.clear()

    def drop(self, key: str) -> None:
        with self._lock:
            self._items.pop(key, None)


class RateLimiter:
    """Token bucket per key: ``rate`` tokens per second, at most ``burst`` saved up. In process
    memory: right only while one server process serves every request (SQLite)."""

    blocking = False

    def __init__(self, rate: float, burst: int, max_keys: int = 100_000):
        self.rate, self.burst, self.max_keys = float(rate), float(burst), max_keys
        self._buckets: dict[str, tuple[float, float]] = {}
        self._lock = threading.Lock()

    def allow(self, key: str, cost: float = 1.0) -> bool:
        now = time.monotonic()
        with self._lock:
            tokens, last = self._buckets.get(key, (self.burst, now))
            tokens = min(self.burst, tokens + (now - last) * self.rate)
            ok = tokens >= cost
            if ok:
                tokens -= cost
            if len(self._buckets) >= self.max_keys and key not in self._buckets:
                self._buckets.clear()
            self._buckets[key] = (tokens, now)
            return ok


class DatabaseRateLimiter:
    """The same limit as :class:`RateLimiter`, kept in the ``rate_limits`` table so that every
    server process on the database shares it.

    Generic cell rate algorithm: each request of cost c moves the key's theoretical arrival time
    ``tat`` forward by ``c / rate`` seconds (from now, if ``tat`` lies in the past); it is refused,
    leaving ``tat`` unchanged, when that would put ``tat`` more than ``burst / rate`` seconds ahead
    of now. One upsert per request, atomic on SQLite and PostgreSQL; on PostgreSQL without waiting
    for the WAL flush (losing the last limits in a crash is harmless)."""

    blocking = True

    def __init__(self, db, namespace: str, rate: float, burst: int, clock=time.time, prune_every: int = 1000):
        self.db, self.namespace = db, namespace
        self.rate, self.burst, self.clock = float(rate), float(burst), clock
        self._calls = itertools.count(1)
        self._prune_every = prune_every
        greatest = "MAX" if db.is_sqlite else "GREATEST"
        self._sql = text(
            "INSERT INTO rate_limits (key, tat) VALUES (:key, :first) "
            f"ON CONFLICT (key) DO UPDATE SET tat = {greatest}(rate_limits.tat, :now) + :step "
            f"WHERE {greatest}(rate_limits.tat, :now) + :step - :window <= :now RETURNING tat"
        )

    def allow(self, key: str, cost: float = 1.0) -> bool:
        now = self.clock()
        step, window = cost / self.rate, self.burst / self.rate
        if step > window:
            return False
        params = {"key": f"{self.namespace}:{key}"[:100], "first": now + step, "now": now, "step": step,
                  "window": window}
        with self.db.write_connection() as conn:
            if not self.db.is_sqlite:
                conn.exec_driver_sql("SET LOCAL synchronous_commit = off")
            allowed = conn.execute(self._sql, params).first() is not None
            if next(self._calls) % self._prune_every == 0:  # a row in the past means a full burst: as if absent
                conn.execute(delete(models.RateLimit).where(models.RateLimit.tat < now))
        return allowed


def make_rate_limiter(settings, db, namespace: str, rate: float, burst: int):
    """A :class:`DatabaseRateLimiter` when the settings share limits between processes, else a
    :class:`RateLimiter`."""
    if settings.shared_rate_limits:
        return DatabaseRateLimiter(db, namespace, rate, burst)
    return RateLimiter(rate, burst)


class BodySizeLimit:
    """ASGI middleware: answer 413 to bodies over the limit, whether or not Content-Length is sent.

    Multipart uploads (``/stimuli/upload``) get ``upload_limit``; a path matching one of
    ``path_limits`` (regular expression, limit) gets that limit (recording chunks); every other
    request ``limit``.
    """

    def __init__(self, app: ASGIApp, limit: int, upload_limit: int,
                 path_limits: tuple[tuple[str, int], ...] = ()):
        self.app, self.limit, self.upload_limit = app, limit, upload_limit
        self.path_limits = [(re.compile(p), n) for p, n in path_limits]

    def _limit(self, path: str) -> int:
        for pattern, n in self.path_limits:
            if pattern.match(path):
                return n
        return self.upload_limit if path.endswith("/upload") else self.limit

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        limit = self._limit(scope["path"])
        has_length = False
        for name, value in scope.get("headers", []):
            if name == b"content-length":
                has_length = True
                try:
                    too_big = int(value) > limit
                except ValueError:
                    too_big = True
                if too_big:
                    await _send_413(send, limit)
                    return
        if not has_length:
            # Chunked (or length-less) body: read it here, up to the limit, before the app sees it.
            # Raising from inside the app's receive() would reach FastAPI's body parser, which turns
            # every error into a 400.
            buffered, size = [], 0
            while True:
                message = await receive()
                buffered.append(message)
                if message["type"] != "http.request":
                    break
                size += len(message.get("body", b""))
                if size > limit:
                    await _send_413(send, limit)
                    return
                if not message.get("more_body", False):
                    break

            upstream = receive

            async def replay():
                return buffered.pop(0) if buffered else await upstream()

            receive = replay
        received = 0
        started = False

        async def limited_receive():
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > limit:
                    raise _BodyTooLarge()
            return message

        async def tracking_send(message):
            nonlocal started
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, limited_receive, tracking_send)
        except _BodyTooLarge:
            if not started:
                await _send_413(send, limit)


ISOLATION_HEADERS = (
    (b"cross-origin-opener-policy", b"same-origin"),
    (b"cross-origin-embedder-policy", b"require-corp"),
    # public assets (scripts, models, wasm) may be loaded by isolated pages on other origins
    (b"cross-origin-resource-policy", b"cross-origin"),
)


#: What a response that must stay out of isolation sends under ``cross_origin_isolation: auto`` (the
#: participant page of a study with stimuli from elsewhere): the middleware adds no header a response
#: already carries.
NOT_ISOLATED_HEADERS = {"Cross-Origin-Opener-Policy": "unsafe-none", "Cross-Origin-Embedder-Policy": "unsafe-none"}


class SecurityHeaders:
    """ASGI middleware: ``nosniff`` and ``DENY`` framing on every response, plus a ``Server-Timing``
    header with the time the app spent on the request (ms; the load test reads it). With ``isolate``
    'on' or 'auto' (setting ``cross_origin_isolation``) also :data:`ISOLATION_HEADERS` on every
    response that does not send its own (:data:`NOT_ISOLATED_HEADERS`), so that the server's pages and
    workers are cross-origin isolated and may use wasm threads."""

    def __init__(self, app: ASGIApp, isolate: str = "off"):
        self.app = app
        if isolate not in ("auto", "on", "off"):
            raise ValueError(f"isolate must be 'auto', 'on' or 'off', not {isolate!r}")
        self.isolate = isolate != "off"

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        t0 = time.perf_counter()

        async def wrapped(message):
            if message["type"] == "http.response.start":
                headers = list(message.get("headers", []))
                names = {k.lower() for k, _ in headers}
                if b"x-content-type-options" not in names:
                    headers.append((b"x-content-type-options", b"nosniff"))
                if b"x-frame-options" not in names:
                    headers.append((b"x-frame-options", b"DENY"))
                if self.isolate:
                    headers.extend(h for h in ISOLATION_HEADERS if h[0] not in names)
                headers.append((b"server-timing", f"app;dur={(time.perf_counter() - t0) * 1000:.2f}".encode()))
                message = {**message, "headers": headers}
            await send(message)

        await self.app(scope, receive, wrapped)


class _BodyTooLarge(Exception):
    pass


async def _send_413(send: Send, limit: int) -> None:
    body = f'{{"detail":"request body larger than {limit} bytes"}}'.encode()
    await send(
        {
            "type": "http.response.start",
            "status": 413,
            "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())],
        }
    )
    await send({"type": "http.response.body", "body": body})
