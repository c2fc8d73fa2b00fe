"""Simulated participants for the load and fault tests (``benchmarks/load_ingest.py``,
``benchmarks/fault_ingest.py``, ``tests/server/test_fault.py``).

Each simulated participant behaves like the browser's upload queue (``web/public/study/upload_queue.js``):
it records gaze at ``rate_hz`` (synthetic values), closes a batch every ``batch_interval_s``, numbers
batches 0, 1, 2, ... and keeps them in a local queue; one sender sends the oldest batch until it is
acknowledged (2xx), retrying with exponential backoff plus jitter on network errors, 5xx and 429.
Everything runs on loopback against a server started here in a subprocess.
"""

from __future__ import annotations

import asyncio
import json
import os
import random
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import numpy as np


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class ServerProcess:
    """``uvicorn`` running ``create_app`` in a child process on 127.0.0.1 (killable, restartable).

    With ``workers > 1``, uvicorn's supervisor and its worker processes; the whole process group is
    killed and stopped together."""

    def __init__(self, data_dir: Path, port: int | None = None, env: dict[str, str] | None = None,
                 log_path: Path | None = None, workers: int = 1):
        self.data_dir, self.port, self.workers = Path(data_dir), port or free_port(), workers
        self.env = {**os.environ, "WEBEYETRACK_DATA_DIR": str(self.data_dir), **(env or {})}
        self.log_path = log_path or self.data_dir / "server.log"
        self.proc: subprocess.Popen | None = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self, timeout_s: float = 30.0) -> None:
        self.log_path.parent.mkdir(parents=True, exist_ok=True)
        log = open(self.log_path, "ab")  # noqa: SIM115 - closed with the process
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "uvicorn", "--factory", "webeyetrack.server.app:create_app", "--host",
             "127.0.0.1", "--port", str(self.port), "--log-level", "warning", "--no-access-log",
             "--no-proxy-headers", "--workers", str(self.workers)],
            env=self.env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
        )
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited with {self.proc.returncode}; see {self.log_path}")
            try:
                if httpx.get(self.url + "/api/health", timeout=1.0).status_code == 200:
                    return
            except httpx.HTTPError:
                pass
            time.sleep(0.1)
        raise RuntimeError(f"server did not start within {timeout_s} s; see {self.log_path}")

    def _signal_group(self, sig: int) -> None:
        try:
            os.killpg(self.proc.pid, sig)  # start_new_session: the group id is the child's pid
        except ProcessLookupError:
            pass

    def kill(self) -> None:
        """SIGKILL to every server process: no graceful shutdown, in-flight requests are cut off."""
        if self.proc and self.proc.poll() is None:
            self._signal_group(signal.SIGKILL)
            self.proc.wait(10)

    def stop(self) -> None:
        if self.proc and self.proc.poll() is None:
            self._signal_group(signal.SIGTERM)
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                self.kill()
        if self.proc:
            self._signal_group(signal.SIGKILL)  # workers left behind by a supervisor that died first
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline and self.running_in_group():
                time.sleep(0.05)

    def running_in_group(self) -> list[int]:
        """Pids of this server's processes still running (zombies excluded), Linux /proc."""
        if not self.proc:
            return []
        pids = []
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                fields = stat.read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[2]) == self.proc.pid and fields[0] != "Z":  # fields: state, ppid, pgrp, ...
                pids.append(int(stat.parent.name))
        return pids


@dataclass
class Participant:
    index: int
    session_token: str | None = None
    #: t_ms of every sample produced, in order (what must end up stored exactly once)
    produced_t_ms: list[float] = field(default_factory=list)
    queue: list[dict] = field(default_factory=list)
    next_seq: int = 0
    acked: int = 0
    duplicates: int = 0
    retries: int = 0
    latencies_ms: list[float] = field(default_factory=list)
    server_ms: list[float] = field(default_factory=list)
    errors: dict[str, int] = field(default_factory=dict)


@dataclass
class RawResponse:
    status_code: int
    headers: dict[str, str]
    body: bytes

    def json(self):
        return json.loads(self.body)

    @property
    def text(self) -> str:
        return self.body.decode("utf-8", "replace")


class RawConnection:
    """A minimal keep-alive HTTP/1.1 client on asyncio streams (one per simulated participant).

    httpx costs several ms of CPU per request, which on a small machine makes the load generator,
    not the server, the bottleneck; this sends the same bytes a browser would, for far less."""

    def __init__(self, base_url: str, timeout_s: float = 10.0):
        hostport = base_url.split("://", 1)[1].rstrip("/")
        self.host, port = hostport.rsplit(":", 1)
        self.port, self.timeout_s = int(port), timeout_s
        self.reader: asyncio.StreamReader | None = None
        self.writer: asyncio.StreamWriter | None = None

    async def post(self, path: str, payload: dict, headers: dict[str, str]) -> RawResponse:
        try:
            return await asyncio.wait_for(self._post(path, json.dumps(payload).encode(), headers), self.timeout_s)
        except (TimeoutError, OSError, asyncio.IncompleteReadError, ValueError) as exc:
            await self.close()
            raise ConnectionError(type(exc).__name__) from exc

    async def _post(self, path: str, body: bytes, headers: dict[str, str]) -> RawResponse:
        if self.writer is None:
            self.reader, self.writer = await asyncio.open_connection(self.host, self.port)
        head = [f"POST {path} HTTP/1.1", f"Host: {self.host}:{self.port}", "Content-Type: application/json",
                f"Content-Length: {len(body)}", *(f"{k}: {v}" for k, v in headers.items())]
        self.writer.write(("\r\n".join(head) + "\r\n\r\n").encode() + body)
        await self.writer.drain()
        status_line = await self.reader.readline()
        if not status_line:
            raise asyncio.IncompleteReadError(b"", None)
        status = int(status_line.split()[1])
        resp_headers: dict[str, str] = {}
        while True:
            line = await self.reader.readline()
            if line in (b"\r\n", b"\n", b""):
                break
            k, _, v = line.decode("latin-1").partition(":")
            resp_headers[k.strip().lower()] = v.strip()
        data = await self.reader.readexactly(int(resp_headers.get("content-length", "0")))
        if resp_headers.get("connection", "").lower() == "close":
            await self.close()
        return RawResponse(status, resp_headers, data)

    async def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            try:
                await self.writer.wait_closed()
            except OSError:
                pass
        self.reader = self.writer = None


def _server_timing(headers) -> float | None:
    value = headers.get("server-timing", "")
    if "dur=" in value:
        try:
            return float(value.split("dur=", 1)[1].split(",")[0].split(";")[0])
        except ValueError:
            return None
    return None


async def _post_with_retry(conn: RawConnection, p: Participant, path: str, payload: dict, headers: dict,
                           stop_at: float, ok=(200, 201)) -> RawResponse | None:
    """POST until an accepted status arrives (or ``stop_at``); backoff 0.1 s * 2^k, capped at 3 s."""
    attempt = 0
    while time.monotonic() < stop_at:
        t0 = time.perf_counter()
        try:
            r = await conn.post(path, payload, headers)
        except ConnectionError as exc:
            key = str(exc)
        else:
            if r.status_code in ok:
                p.latencies_ms.append((time.perf_counter() - t0) * 1000)
                st = _server_timing(r.headers)
                if st is not None:
                    p.server_ms.append(st)
                return r
            if 400 <= r.status_code < 500 and r.status_code not in (408, 429):
                raise RuntimeError(f"participant {p.index}: {path} answered {r.status_code}: {r.text[:200]}")
            key = f"http_{r.status_code}"
        p.errors[key] = p.errors.get(key, 0) + 1
        p.retries += 1
        delay = min(3.0, 0.1 * 2**attempt) * (0.5 + random.random())
        attempt += 1
        await asyncio.sleep(delay)
    return None


async def run_participant(base_url: str, link_token: str, p: Participant,
                          duration_s: float, rate_hz: float, batch_interval_s: float, drain_timeout_s: float,
                          seed: int = 0) -> Participant:
    rng = np.random.default_rng(seed + p.index)
    give_up = time.monotonic() + duration_s + drain_timeout_s
    conn = RawConnection(base_url)
    r = await _post_with_retry(conn, p, "/api/participant/sessions", {
        "link_token": link_token, "consent": True, "gaze_source": "loadsim",
        "device": {"user_agent": "loadsim"}, "screen": {"width_px": 1920, "height_px": 1080},
    }, {}, give_up, ok=(201,))
    if r is None:
        raise RuntimeError(f"participant {p.index} could not start a session")
    p.session_token = r.json()["session_token"]
    headers = {"Authorization": f"Bearer {p.session_token}"}
    recording_done = asyncio.Event()
    new_batch = asyncio.Event()

    async def record():
        t_start = time.monotonic()
        n_per_batch = max(1, round(rate_hz * batch_interval_s))
        x, y = 0.0, 0.0
        for k in range(max(1, round(duration_s / batch_interval_s))):
            # absolute schedule: a late wake-up does not shift the following batches
            await asyncio.sleep(max(0.0, t_start + (k + 1) * batch_interval_s - time.monotonic()))
            samples = []
            for _ in range(n_per_batch):
                t_ms = len(p.produced_t_ms) * 1000.0 / rate_hz
                x = float(np.clip(x + rng.normal(0, 0.02), -0.5, 0.5))
                y = float(np.clip(y + rng.normal(0, 0.02), -0.5, 0.5))
                lost = rng.random() < 0.02
                samples.append({"t_ms": t_ms, "x": None if lost else round(x, 5), "y": None if lost else round(y, 5),
                                "state": "noFace" if lost else "ok", "confidence": round(float(rng.random()), 3)})
                p.produced_t_ms.append(t_ms)
            markers = []
            if p.next_seq % 5 == 0:
                markers.append({"t_ms": samples[0]["t_ms"], "kind": "custom", "label": f"tick {p.next_seq}"})
            p.queue.append({"seq": p.next_seq, "samples": samples, "markers": markers})
            p.next_seq += 1
            new_batch.set()
        recording_done.set()
        new_batch.set()

    async def send():
        while True:
            if not p.queue:
                if recording_done.is_set():
                    return
                new_batch.clear()
                await new_batch.wait()
                continue
            batch = p.queue[0]
            r = await _post_with_retry(conn, p, "/api/participant/session/batches", batch, headers, give_up)
            if r is None:
                return  # gave up: the verification will report the missing samples
            if r.json().get("duplicate"):
                p.duplicates += 1
            p.queue.pop(0)
            p.acked += 1

    await asyncio.gather(record(), send())
    await conn.close()
    return p


def setup_study(base_url: str, researcher_token: str, n_sessions: int) -> str:
    """Create a study and one link good for ``n_sessions`` sessions; return the link token."""
    h = {"Authorization": f"Bearer {researcher_token}"}
    with httpx.Client(base_url=base_url, headers=h, timeout=30) as c:
        study = c.post("/api/studies", json={"name": "load test", "consent_text": "synthetic"}).raise_for_status()
        links = c.post(f"/api/studies/{study.json()['id']}/links", json={"max_sessions": n_sessions})
        return links.raise_for_status().json()[0]["token"]


async def simulate(base_url: str, link_token: str, n: int, duration_s: float, rate_hz: float = 30.0,
                   batch_interval_s: float = 1.0, drain_timeout_s: float = 60.0, progress=None) -> list[Participant]:
    participants = [Participant(i) for i in range(n)]

    async def one(p):
        await asyncio.sleep(random.random() * batch_interval_s)  # spread the starts
        return await run_participant(base_url, link_token, p, duration_s, rate_hz, batch_interval_s,
                                     drain_timeout_s)

    tasks = [asyncio.create_task(one(p)) for p in participants]
    if progress is not None:
        progress_task = asyncio.create_task(progress(participants))
    await asyncio.gather(*tasks)
    if progress is not None:
        progress_task.cancel()
    return participants


def verify_exactly_once(database_url: str, participants: list[Participant]) -> dict:
    """Compare, per session, the stored samples with what the participant produced."""
    from sqlalchemy import create_engine, text
    from webeyetrack.server.security import hash_token

    engine = create_engine(database_url)
    missing = duplicated = extra = n_stored = 0
    bad_sessions = 0
    with engine.connect() as conn:
        for p in participants:
            sid = conn.execute(text("SELECT id FROM sessions WHERE token_hash = :h"),
                               {"h": hash_token(p.session_token)}).scalar_one()
            stored = [r[0] for r in conn.execute(
                text("SELECT t_ms FROM gaze_samples WHERE session_id = :s ORDER BY t_ms"), {"s": sid})]
            expected = sorted(p.produced_t_ms)
            if stored != expected:
                bad_sessions += 1
                s_set, e_set = set(stored), set(expected)
                missing += len(e_set - s_set)
                extra += len(s_set - e_set)
                duplicated += len(stored) - len(s_set)
            n_stored += len(stored)
    engine.dispose()
    return {"produced": sum(len(p.produced_t_ms) for p in participants), "stored": int(n_stored),
            "missing": missing, "duplicated": duplicated, "unexpected": extra, "bad_sessions": bad_sessions}


def latency_summary(values: list[float]) -> dict:
    if not values:
        return {}
    a = np.asarray(values)
    return {"n": int(a.size), "p50_ms": float(np.percentile(a, 50)), "p95_ms": float(np.percentile(a, 95)),
            "p99_ms": float(np.percentile(a, 99)), "max_ms": float(a.max())}


def prepare_server(data_dir: Path, env: dict[str, str] | None = None,
                   workers: int = 1) -> tuple[ServerProcess, str, str]:
    """Migrate the database in ``data_dir`` (or ``DATABASE_URL`` in ``env``), create a researcher,
    and return (server, researcher token, SQLAlchemy URL) with the server not yet started."""
    from webeyetrack.server import migrate
    from webeyetrack.server.cli import create_researcher
    from webeyetrack.server.db import database_from_settings
    from webeyetrack.server.settings import Settings

    env = {"WEBEYETRACK_SESSION_CREATE_BURST": "100000", "WEBEYETRACK_SESSION_CREATE_PER_MIN": "100000", **(env or {})}
    overrides = {"data_dir": data_dir}
    if env.get("DATABASE_URL"):
        overrides["database_url"] = env["DATABASE_URL"]
    settings = Settings(**overrides)
    db = database_from_settings(settings)
    migrate.upgrade(db.engine)
    token = create_researcher(db, f"loadsim-{random.randrange(1 << 30)}")
    db.dispose()
    return ServerProcess(data_dir, env=env, workers=workers), token, settings.sqlalchemy_url


async def kill_and_restart(server: ServerProcess, kill_at_s: float, down_s: float, log=print, kills: int = 1,
                           every_s: float = 5.0) -> dict:
    """SIGKILL the server ``kill_at_s`` after the call, keep it down ``down_s``, start it again;
    repeat ``kills`` times, ``every_s`` apart (kill to kill)."""
    t_start = time.monotonic()
    downtimes = []
    for k in range(kills):
        await asyncio.sleep(max(0.0, t_start + kill_at_s + k * every_s - time.monotonic()))
        t0 = time.monotonic()
        server.kill()
        log(f"server killed (SIGKILL) at t={t0 - t_start:.1f} s")
        await asyncio.sleep(down_s)
        await asyncio.to_thread(server.start)
        downtimes.append(time.monotonic() - t0)
        log(f"server restarted, down for {downtimes[-1]:.1f} s")
    return {"kills": kills, "downtime_s": [round(d, 2) for d in downtimes]}


def run_fault_test(data_dir: Path, n: int, duration_s: float, kill_at_s: float, down_s: float,
                   rate_hz: float = 30.0, batch_interval_s: float = 0.5, env: dict[str, str] | None = None,
                   log=print, kills: int = 1, every_s: float = 5.0, workers: int = 1) -> dict:
    """Participants stream while the server is killed and restarted; returns the verification."""
    server, token, url = prepare_server(data_dir, env, workers)
    server.start()
    try:
        link = setup_study(server.url, token, n)

        async def main():
            killer = asyncio.create_task(kill_and_restart(server, kill_at_s, down_s, log, kills, every_s))
            parts = await simulate(server.url, link, n, duration_s, rate_hz, batch_interval_s, drain_timeout_s=60)
            return parts, await killer

        parts, fault = asyncio.run(main())
    finally:
        server.stop()
    result = verify_exactly_once(url, parts)
    result.update(fault)
    result["retries"] = sum(p.retries for p in parts)
    result["duplicate_acks"] = sum(p.duplicates for p in parts)
    errors: dict[str, int] = {}
    for p in parts:
        for k, v in p.errors.items():
            errors[k] = errors.get(k, 0) + v
    result["errors"] = errors
    return result
