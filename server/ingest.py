"""Exactly-once storage of upload batches.

A batch is identified by (session, seq). The first time it arrives, its samples, markers, fixations and an
``ingest_batches`` row are written in ONE transaction, so either all of it is stored or none. A
retry of the same batch (same seq, same content) hits the unique constraint and is acknowledged
as a duplicate without storing anything; the same seq with different content is a client bug and
answers 409. Clients therefore retry until acknowledged, and nothing is lost or stored twice.

Only an open session (status ``started``) takes new batches: the status is read in the storing
transaction itself, with a share lock on PostgreSQL, so a finish committed by any server process
either precedes the batch (409) or waits for it to commit.
"""

from __future__ import annotations

import hashlib

from sqlalchemy import insert, select
from sqlalchemy.exc import IntegrityError
from webeyetrack.server import models
from webeyetrack.server.db import Database
from webeyetrack.server.schemas import BatchAck, BatchIn


class BatchConflict(Exception):
    """The same (session, seq) was stored before with different content."""


class SessionGone(Exception):
    """The session was deleted (its study was deleted) while its participant still uploads."""


class SessionClosed(Exception):
    """The session was finished; it takes no new batches (a retry of a stored one is still acknowledged)."""


def _closed(seq: int) -> SessionClosed:
    return SessionClosed(f"batch {seq}: this session is finished; it accepts no more data")


def _session_status(conn, session_ids) -> dict[int, str]:
    """Status of each existing session, share-locked until the transaction ends (PostgreSQL)."""
    rows = conn.execute(select(models.StudySession.id, models.StudySession.status)
                        .where(models.StudySession.id.in_(sorted(session_ids)))
                        .order_by(models.StudySession.id).with_for_update(read=True))
    return {r.id: r.status for r in rows}


def payload_hash(batch: BatchIn) -> str:
    """SHA-256 of the validated batch in canonical JSON (field order fixed by the schema)."""
    return hashlib.sha256(batch.model_dump_json().encode("utf-8")).hexdigest()


_SAMPLE_COLS = ("session_id", "seq", "idx", "t_ms", "x", "y", "state", "fixation_id", "confidence", "distance_cm",
                "head_yaw_deg", "head_pitch_deg", "head_roll_deg", "head_x_cm", "head_y_cm", "head_z_cm")
_MARKER_COLS = ("session_id", "seq", "idx", "t_ms", "kind", "stimulus_id", "label")
_FIXATION_COLS = ("session_id", "seq", "idx", "fixation_id", "onset_ms", "duration_ms", "x", "y", "n_samples")


def _rows(session_id: int, batch: BatchIn) -> tuple[list[tuple], list[tuple], list[tuple]]:
    """(samples, markers, fixations) of one batch as DBAPI row tuples in the column orders above."""
    seq = batch.seq
    samples = [(session_id, seq, i, s.t_ms, s.x, s.y, s.state, s.fixation_id, s.confidence, s.distance_cm,
                s.head_yaw_deg, s.head_pitch_deg, s.head_roll_deg, s.head_x_cm, s.head_y_cm, s.head_z_cm)
               for i, s in enumerate(batch.samples)]
    markers = [(session_id, seq, i, m.t_ms, m.kind, m.stimulus_id, m.label) for i, m in enumerate(batch.markers)]
    fixations = [(session_id, seq, i, f.fixation_id, f.onset_ms, f.duration_ms, f.x, f.y, f.n_samples)
                 for i, f in enumerate(batch.fixations)]
    return samples, markers, fixations


def _insert_sql(db: Database, table: str, cols: tuple[str, ...]) -> str:
    return f"INSERT INTO {table} ({', '.join(cols)}) VALUES ({', '.join([db.placeholder] * len(cols))})"


def _insert_rows(db: Database, conn, samples: list[tuple], markers: list[tuple], fixations: list[tuple]) -> None:
    for table, cols, rows in (("gaze_samples", _SAMPLE_COLS, samples), ("markers", _MARKER_COLS, markers),
                              ("fixations", _FIXATION_COLS, fixations)):
        if rows:
            conn.exec_driver_sql(_insert_sql(db, table, cols), rows)


def store_batch(db: Database, session_id: int, batch: BatchIn) -> BatchAck:
    """Store ``batch`` for ``session_id`` once; see the module docstring for the protocol.

    Samples and markers go through the DBAPI's ``executemany`` (rows as tuples): at 30 rows per
    batch and hundreds of batches per second the ORM's per-row bookkeeping would dominate."""
    digest = payload_hash(batch)
    seq = batch.seq
    sample_rows, marker_rows, fixation_rows = _rows(session_id, batch)
    try:
        with db.write_connection() as conn:
            state = _session_status(conn, [session_id]).get(session_id)
            if state is None:
                raise SessionGone(f"session {session_id} no longer exists")
            if state != "started":
                stored = conn.execute(select(models.IngestBatch.payload_sha256).where(
                    models.IngestBatch.session_id == session_id, models.IngestBatch.seq == seq)).scalar_one_or_none()
                if stored is None:
                    raise _closed(seq)
                if stored != digest:
                    raise BatchConflict(f"batch {seq} was stored before with different content")
                return BatchAck(seq=seq, duplicate=True, stored_samples=0, stored_markers=0)
            conn.execute(
                insert(models.IngestBatch).values(
                    session_id=session_id, seq=seq, payload_sha256=digest, n_samples=len(sample_rows),
                    n_markers=len(marker_rows), n_fixations=len(fixation_rows), received_at=models.utcnow(),
                )
            )
            _insert_rows(db, conn, sample_rows, marker_rows, fixation_rows)
    except IntegrityError:
        with db.read() as s:
            stored = s.execute(
                select(models.IngestBatch.payload_sha256).where(
                    models.IngestBatch.session_id == session_id, models.IngestBatch.seq == seq
                )
            ).scalar_one_or_none()
        if stored is None:  # not a duplicate: the foreign key failed, the session is gone
            raise SessionGone(f"session {session_id} no longer exists") from None
        if stored != digest:
            raise BatchConflict(f"batch {seq} was stored before with different content") from None
        return BatchAck(seq=seq, duplicate=True, stored_samples=0, stored_markers=0)
    return BatchAck(seq=seq, duplicate=False, stored_samples=len(sample_rows), stored_markers=len(marker_rows))


class GroupWriter:
    """One writer thread that stores the batches of many concurrent requests in ONE transaction
    (group commit): under load, requests that arrive while a transaction is being written are
    committed together in the next one, so the per-commit cost is shared. The exactly-once rules
    are those of :func:`store_batch`: existing (session, seq) pairs are looked up first; a pair seen
    twice is a duplicate (same content) or a conflict (different content). Should the group's
    insert still hit the unique constraint (another server process stored one of its batches in
    between), the group falls back to :func:`store_batch` one by one.
    """

    def __init__(self, db: Database, max_group: int = 64):
        import queue
        import threading

        self.db, self.max_group = db, max_group
        self._queue: queue.Queue = queue.Queue()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()

    async def submit(self, session_id: int, batch: BatchIn) -> BatchAck:
        import asyncio

        loop = asyncio.get_running_loop()
        fut = loop.create_future()
        self._ensure_thread()
        self._queue.put([session_id, batch, None, loop, fut])  # hashed in the writer thread
        return await fut

    def _ensure_thread(self) -> None:
        import threading

        with self._lock:
            if self._thread is None or not self._thread.is_alive():
                self._thread = threading.Thread(target=self._run, name="ingest-writer", daemon=True)
                self._thread.start()

    def close(self) -> None:
        if self._thread is not None and self._thread.is_alive():
            self._queue.put(None)
            self._thread.join(10)

    def _run(self) -> None:
        import queue

        while True:
            item = self._queue.get()
            if item is None:
                return
            group = [item]
            while len(group) < self.max_group:
                try:
                    nxt = self._queue.get_nowait()
                except queue.Empty:
                    break
                if nxt is None:
                    self._queue.put(None)
                    break
                group.append(nxt)
            try:
                results = self._store_group(group)
            except IntegrityError:
                results = []
                for session_id, batch, _digest, _loop, _fut in group:
                    try:
                        results.append(store_batch(self.db, session_id, batch))
                    except Exception as exc:  # noqa: BLE001 - handed to the request
                        results.append(exc)
            except Exception as exc:  # noqa: BLE001 - handed to every request of the group
                results = [exc] * len(group)
            for (_s, _b, _d, loop, fut), res in zip(group, results, strict=True):
                loop.call_soon_threadsafe(_resolve, fut, res)

    def _store_group(self, group) -> list:
        for g in group:
            g[2] = payload_hash(g[1])
        sessions = sorted({g[0] for g in group})
        seqs = sorted({g[1].seq for g in group})
        results: list = [None] * len(group)
        new: list[int] = []
        with self.db.write_connection() as conn:
            status = _session_status(conn, sessions)
            stored = {
                (r.session_id, r.seq): r.payload_sha256
                for r in conn.execute(
                    select(models.IngestBatch.session_id, models.IngestBatch.seq, models.IngestBatch.payload_sha256)
                    .where(models.IngestBatch.session_id.in_(sessions), models.IngestBatch.seq.in_(seqs))
                )
            }
            for i, (session_id, batch, digest, _loop, _fut) in enumerate(group):
                key = (session_id, batch.seq)
                if key in stored:
                    results[i] = (BatchAck(seq=batch.seq, duplicate=True, stored_samples=0, stored_markers=0)
                                  if stored[key] == digest else
                                  BatchConflict(f"batch {batch.seq} was stored before with different content"))
                    continue
                if session_id not in status:
                    results[i] = SessionGone(f"session {session_id} no longer exists")
                    continue
                if status[session_id] != "started":
                    results[i] = _closed(batch.seq)
                    continue
                stored[key] = digest
                new.append(i)
            if new:
                now = models.utcnow()
                conn.execute(insert(models.IngestBatch), [
                    {"session_id": group[i][0], "seq": group[i][1].seq, "payload_sha256": group[i][2],
                     "n_samples": len(group[i][1].samples), "n_markers": len(group[i][1].markers),
                     "n_fixations": len(group[i][1].fixations), "received_at": now}
                    for i in new
                ])
                rows = [_rows(group[i][0], group[i][1]) for i in new]
                _insert_rows(self.db, conn, *([r for part in rows for r in part[k]] for k in range(3)))
        for i in new:
            b = group[i][1]
            results[i] = BatchAck(seq=b.seq, duplicate=False, stored_samples=len(b.samples),
                                  stored_markers=len(b.markers))
        return results


def _resolve(fut, result) -> None:
    if fut.done():
        return
    if isinstance(result, BaseException):
        fut.set_exception(result)
    else:
        fut.set_result(result)
