"""Exactly-once storage of upload batches.

A batch is identified by (session, seq). The first time it arrives, its samples and markers and an
``ingest_batches`` row are written in ONE transaction, so either all of it is stored or none. A
retry of the same batch (same seq, same content) hits the unique constraint and is acknowledged
as a duplicate without storing anything; the same seq with different content is a client bug and
answers 409. Clients therefore retry until acknowledged, and nothing is lost or stored twice.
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


def payload_hash(batch: BatchIn) -> str:
    """SHA-256 of the validated batch in canonical JSON (field order fixed by the schema)."""
    return hashlib.sha256(batch.model_dump_json().encode("utf-8")).hexdigest()


_SAMPLE_COLS = ("session_id", "seq", "idx", "t_ms", "x", "y", "state", "fixation_id", "confidence", "distance_cm")
_MARKER_COLS = ("session_id", "seq", "idx", "t_ms", "kind", "stimulus_id", "label")


def _insert_sql(db: Database, table: str, cols: tuple[str, ...]) -> str:
    return f"INSERT INTO {table} ({', '.join(cols)}) VALUES ({', '.join([db.placeholder] * len(cols))})"


def store_batch(db: Database, session_id: int, batch: BatchIn) -> BatchAck:
    """Store ``batch`` for ``session_id`` once; see the module docstring for the protocol.

    Samples and markers go through the DBAPI's ``executemany`` (rows as tuples): at 30 rows per
    batch and hundreds of batches per second the ORM's per-row bookkeeping would dominate."""
    digest = payload_hash(batch)
    seq = batch.seq
    sample_rows = [(session_id, seq, i, s.t_ms, s.x, s.y, s.state, s.fixation_id, s.confidence, s.distance_cm)
                   for i, s in enumerate(batch.samples)]
    marker_rows = [(session_id, seq, i, m.t_ms, m.kind, m.stimulus_id, m.label) for i, m in enumerate(batch.markers)]
    try:
        with db.write_connection() as conn:
            conn.execute(
                insert(models.IngestBatch).values(
                    session_id=session_id, seq=seq, payload_sha256=digest, n_samples=len(sample_rows),
                    n_markers=len(marker_rows), received_at=models.utcnow(),
                )
            )
            if sample_rows:
                conn.exec_driver_sql(_insert_sql(db, "gaze_samples", _SAMPLE_COLS), sample_rows)
            if marker_rows:
                conn.exec_driver_sql(_insert_sql(db, "markers", _MARKER_COLS), marker_rows)
    except IntegrityError:
        with db.read() as s:
            stored = s.execute(
                select(models.IngestBatch.payload_sha256).where(
                    models.IngestBatch.session_id == session_id, models.IngestBatch.seq == seq
                )
            ).scalar_one_or_none()
        if stored is None:  # pragma: no cover - integrity error for another reason (e.g. FK)
            raise
        if stored != digest:
            raise BatchConflict(f"batch {seq} was stored before with different content") from None
        return BatchAck(seq=seq, duplicate=True, stored_samples=0, stored_markers=0)
    return BatchAck(seq=seq, duplicate=False, stored_samples=len(sample_rows), stored_markers=len(marker_rows))
