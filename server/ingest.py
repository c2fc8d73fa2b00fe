"""Exactly-once storage of upload batches.

A batch is identified by (session, seq). The first time it arrives, its samples and markers and an
``ingest_batches`` row are written in ONE transaction, so either all of it is stored or none. A
retry of the same batch (same seq, same content) hits the unique constraint and is acknowledged
as a duplicate without storing anything; the same seq with different content is a client bug and
answers 409. Clients therefore retry until acknowledged, and nothing is lost or stored twice.
"""

from __future__ import annotations

import hashlib
import json

from sqlalchemy import insert, select
from sqlalchemy.exc import IntegrityError
from webeyetrack.server import models
from webeyetrack.server.db import Database
from webeyetrack.server.schemas import BatchAck, BatchIn


class BatchConflict(Exception):
    """The same (session, seq) was stored before with different content."""


def payload_hash(batch: BatchIn) -> str:
    canonical = json.dumps(batch.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


def store_batch(db: Database, session_id: int, batch: BatchIn) -> BatchAck:
    digest = payload_hash(batch)
    sample_rows = [
        {"session_id": session_id, "seq": batch.seq, "idx": i, **s.model_dump()} for i, s in enumerate(batch.samples)
    ]
    marker_rows = [
        {"session_id": session_id, "seq": batch.seq, "idx": i, **m.model_dump()} for i, m in enumerate(batch.markers)
    ]
    try:
        with db.write() as s:
            s.execute(
                insert(models.IngestBatch).values(
                    session_id=session_id,
                    seq=batch.seq,
                    payload_sha256=digest,
                    n_samples=len(sample_rows),
                    n_markers=len(marker_rows),
                    received_at=models.utcnow(),
                )
            )
            if sample_rows:
                s.execute(insert(models.GazeSample), sample_rows)
            if marker_rows:
                s.execute(insert(models.Marker), marker_rows)
    except IntegrityError:
        with db.read() as s:
            stored = s.execute(
                select(models.IngestBatch.payload_sha256).where(
                    models.IngestBatch.session_id == session_id, models.IngestBatch.seq == batch.seq
                )
            ).scalar_one_or_none()
        if stored is None:  # pragma: no cover - integrity error for another reason (e.g. FK)
            raise
        if stored != digest:
            raise BatchConflict(f"batch {batch.seq} was stored before with different content") from None
        return BatchAck(seq=batch.seq, duplicate=True, stored_samples=0, stored_markers=0)
    return BatchAck(seq=batch.seq, duplicate=False, stored_samples=len(sample_rows), stored_markers=len(marker_rows))
