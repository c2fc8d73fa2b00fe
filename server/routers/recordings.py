"""Consented webcam recordings (issue #16, ``docs/study/recording.md``).

Participant side (session token), only when the study's recording mode is on and the participant
accepted its exact consent text:

* ``POST /api/participant/session/recordings``: start (or, with the same uid, resume) a recording.
* ``PUT .../recordings/{uid}/chunks/{index}``: store one chunk exactly once (raw bytes, with
  ``X-Content-Sha256``). Retries are safe; other bytes under a stored index are a conflict.
* ``GET .../recordings/{uid}``: which chunks are stored (a reloaded page resumes from here).
* ``POST .../recordings/{uid}/complete``: check every chunk is there and the whole file's hash,
  store the timeline.

Researcher side: list a study's recordings, delete a session's recordings (audited), export the
study's complete recordings as a dataset (a zip in layout version 1).
"""

from __future__ import annotations

import hashlib
import re
import tempfile
import zipfile
from pathlib import Path as FsPath
from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Path, Query, Request
from fastapi.concurrency import run_in_threadpool
from fastapi.responses import FileResponse, JSONResponse
from sqlalchemy import func, select, update
from sqlalchemy.exc import IntegrityError
from starlette.background import BackgroundTask
from webeyetrack.server import models, schemas
from webeyetrack.server import recordings as store
from webeyetrack.server.db import Database
from webeyetrack.server.routers.common import Id, get_db, owned_session, owned_study
from webeyetrack.server.security import CurrentResearcher, CurrentSession, require_researcher, require_session

participant_router = APIRouter(prefix="/api/participant/session/recordings", tags=["recordings"])
router = APIRouter(prefix="/api", tags=["recordings"])
DB = Annotated[Database, Depends(get_db)]
Participant = Annotated[CurrentSession, Depends(require_session)]
Researcher = Annotated[CurrentResearcher, Depends(require_researcher)]
Uid = Annotated[str, Path(pattern=r"^[A-Za-z0-9_-]{8,64}$", description="the recording's client uid")]
ChunkIndex = Annotated[int, Path(ge=0, le=999_999, description="0, 1, 2, ... in recording order")]
_HEX64 = re.compile(r"^[0-9a-fA-F]{64}$")

#: Paths whose bodies may exceed the general JSON limit (see app.py's BodySizeLimit).
CHUNK_PATH = r"^/api/participant/session/recordings/[^/]+/chunks/[^/]+$"
COMPLETE_PATH = r"^/api/participant/session/recordings/[^/]+/complete$"


class _Error(Exception):
    def __init__(self, status: int, detail: str, **extra):
        self.status, self.detail, self.extra = status, detail, extra

    def response(self) -> JSONResponse:
        return JSONResponse({"detail": self.detail, **self.extra}, self.status)


def _state(s, rec: models.Recording) -> schemas.RecordingState:
    idx = s.execute(select(models.RecordingChunk.index).where(models.RecordingChunk.recording_id == rec.id)
                    .order_by(models.RecordingChunk.index)).scalars().all()
    return schemas.RecordingState(uid=rec.uid, chunks=list(idx), bytes=rec.bytes, complete=rec.state == "complete")


def _recording(s, me: CurrentSession, uid: str) -> models.Recording:
    rec = s.execute(select(models.Recording).where(models.Recording.session_id == me.id,
                                                   models.Recording.uid == uid)).scalar_one_or_none()
    if rec is None:
        if s.get(models.StudySession, me.id) is None:
            raise _Error(410, "this session no longer exists")
        raise _Error(404, f"no recording {uid} in this session (start it with POST /api/participant/session/recordings)")
    return rec


# ---------------------------------------------------------------- participant side


def _start(db: Database, me: CurrentSession, body: schemas.RecordingCreate, max_per_session: int):
    with db.write() as s:
        study = s.get(models.Study, me.study_id)
        if study is None or s.get(models.StudySession, me.id) is None:
            raise _Error(410, "this session no longer exists")
        if not body.consent.accepted:
            raise _Error(403, "the recording consent was not accepted: nothing may be recorded")
        rec = s.execute(select(models.Recording).where(models.Recording.session_id == me.id,
                                                       models.Recording.uid == body.uid)).scalar_one_or_none()
        if rec is not None:  # resuming: the text this recording was consented with counts, even if changed since
            if body.consent.text_sha256.lower() != rec.consent["text_sha256"]:
                raise _Error(403, "consent.text_sha256 is not the one this recording was started with")
            return _state(s, rec), 200
        cfg = store.settings_of(study)
        if not cfg.enabled:
            raise _Error(403, "this study does not record video")
        if body.consent.text_sha256.lower() != store.consent_sha256(cfg.consent_text):
            raise _Error(403, "consent.text_sha256 is not the SHA-256 of this study's recording consent text "
                              "(it changed, or another text was shown): show the current text and ask again")
        n = s.execute(select(func.count()).select_from(models.Recording)
                      .where(models.Recording.session_id == me.id)).scalar_one()
        if n >= max_per_session:
            raise _Error(409, f"this session has started {n} recordings, the most one session may")
        rec = models.Recording(
            study_id=me.study_id, session_id=me.id, uid=body.uid, state="uploading", bytes=0, n_chunks=0,
            mime_type=body.mime_type, screen=body.screen.model_dump(), device=body.device.model_dump(),
            consent={"text": cfg.consent_text, "text_sha256": body.consent.text_sha256.lower(), "accepted": True,
                     "accepted_at_ms": body.consent.accepted_at_ms})
        s.add(rec)
        try:
            s.flush()
        except IntegrityError:  # the same uid started concurrently (PostgreSQL, several workers)
            raise _Error(409, "this recording is being started by another request; retry") from None
        return schemas.RecordingState(uid=rec.uid, chunks=[], bytes=0, complete=False), 201


@participant_router.post("", response_model=schemas.RecordingState, status_code=201,
                         responses={200: {"model": schemas.RecordingState, "description": "resumed: the stored state"},
                                    403: {"description": "recording off, consent not accepted or not this text"}})
async def start_recording(body: schemas.RecordingCreate, me: Participant, db: DB, request: Request):
    """Start a recording after the participant accepted the study's recording consent text
    (``consent.text_sha256`` = SHA-256 of exactly that UTF-8 text). The same uid again returns
    the stored state (200), so a reloaded page resumes its upload."""
    try:
        state, code = await run_in_threadpool(_start, db, me, body, request.app.state.settings.max_recordings_per_session)
    except _Error as e:
        return e.response()
    return JSONResponse(state.model_dump(), status_code=code)


def _store_chunk(db: Database, root, me: CurrentSession, uid: str, index: int, data: bytes, digest: str):
    with db.read() as s:
        rec = _recording(s, me, uid)
        if rec.state == "complete":
            raise _Error(409, "this recording is complete; it accepts no more chunks")
        old = s.execute(select(models.RecordingChunk).where(models.RecordingChunk.recording_id == rec.id,
                                                            models.RecordingChunk.index == index)).scalar_one_or_none()
        if old is not None:
            return _same_or_conflict(old, uid, index, digest)
        quota = store.settings_of(s.get(models.Study, rec.study_id)).max_bytes_per_study
        _check_quota(s, rec.study_id, quota, len(data))
        rec_id, study_id = rec.id, rec.study_id
    directory = store.recording_dir(root, study_id, me.id, uid)
    path = directory / store.chunk_file(index, digest)
    store.write_atomic(path, data)  # durable before the row says it is stored
    try:
        with db.write() as s:
            rec = s.get(models.Recording, rec_id)
            if rec is None:
                raise _Error(410, "this recording was deleted")
            if rec.state == "complete":
                raise _Error(409, "this recording is complete; it accepts no more chunks")
            _check_quota(s, study_id, quota, len(data))
            s.add(models.RecordingChunk(recording_id=rec_id, index=index, sha256=digest, bytes=len(data)))
            s.flush()
            s.execute(update(models.Recording).where(models.Recording.id == rec_id).values(
                bytes=models.Recording.bytes + len(data), n_chunks=models.Recording.n_chunks + 1))
    except IntegrityError:  # a concurrent retry of the same index won the race
        with db.read() as s:
            old = s.execute(select(models.RecordingChunk).where(models.RecordingChunk.recording_id == rec_id,
                                                                models.RecordingChunk.index == index)).scalar_one_or_none()
        if old is None:  # not a duplicate index: the recording was deleted meanwhile (foreign key)
            path.unlink(missing_ok=True)
            raise _Error(410, "this recording was deleted") from None
        if old.sha256 != digest:
            path.unlink(missing_ok=True)  # ours is an orphan (another name than the stored chunk's)
        return _same_or_conflict(old, uid, index, digest)
    except _Error:
        _discard(db, rec_id, index, digest, path)
        raise
    return schemas.ChunkAck(uid=uid, index=index, bytes=len(data), duplicate=False), 201


def _discard(db: Database, rec_id: int, index: int, digest: str, path) -> None:
    """Remove a chunk file that was written but not stored, unless a stored row names the same file
    (a concurrent request stored these very bytes)."""
    with db.read() as s:
        stored = s.execute(select(models.RecordingChunk.id).where(
            models.RecordingChunk.recording_id == rec_id, models.RecordingChunk.index == index,
            models.RecordingChunk.sha256 == digest)).first()
    if stored is None:
        path.unlink(missing_ok=True)


def _same_or_conflict(old: models.RecordingChunk, uid: str, index: int, digest: str):
    if old.sha256 == digest:
        return schemas.ChunkAck(uid=uid, index=index, bytes=old.bytes, duplicate=True), 200
    raise _Error(409, f"chunk {index} was stored before with other bytes (sha256 {old.sha256})")


def _check_quota(s, study_id: int, quota: int, n: int) -> None:
    used = int(s.execute(select(func.coalesce(func.sum(models.Recording.bytes), 0))
                         .where(models.Recording.study_id == study_id)).scalar_one())
    if used + n > quota:
        raise _Error(507, f"the study's recording storage is full: {used} of {quota} bytes used, this chunk "
                          f"needs {n} more (the researcher can raise recording.max_bytes_per_study or delete "
                          "recordings)", used_bytes=used, max_bytes=quota)


@participant_router.put(
    "/{uid}/chunks/{index}", response_model=schemas.ChunkAck, status_code=201,
    openapi_extra={"requestBody": {"required": True, "content": {"application/octet-stream": {
        "schema": {"type": "string", "format": "binary"}}}}},
    responses={200: {"model": schemas.ChunkAck, "description": "a retry of a stored chunk (duplicate)"},
               400: {"description": "X-Content-Sha256 missing or not the body's SHA-256, or empty body"},
               409: {"description": "this index was stored with other bytes, or the recording is complete"},
               413: {"description": "chunk larger than max_recording_chunk_bytes (8 MiB)"},
               507: {"description": "the study's max_bytes_per_study would be exceeded"}})
async def put_chunk(uid: Uid, index: ChunkIndex, me: Participant, db: DB, request: Request):
    """Store chunk ``index`` (the MediaRecorder Blob's bytes, in order from 0) exactly once. The
    ``X-Content-Sha256`` header carries the body's SHA-256 (hex); the file is durable on disk
    before the answer is sent."""
    settings = request.app.state.settings
    data = await request.body()
    if len(data) > settings.max_recording_chunk_bytes:
        return JSONResponse({"detail": f"chunk larger than {settings.max_recording_chunk_bytes} bytes"}, 413)
    claimed = request.headers.get("x-content-sha256", "")
    if not _HEX64.match(claimed):
        return JSONResponse({"detail": "X-Content-Sha256 header (hex SHA-256 of the body) is required"}, 400)
    if not data:
        return JSONResponse({"detail": "empty chunk"}, 400)
    digest = hashlib.sha256(data).hexdigest()
    if digest != claimed.lower():
        return JSONResponse({"detail": f"body's sha256 is {digest}, not the X-Content-Sha256 sent "
                                       "(the chunk was damaged on the way: send it again)"}, 400)
    try:
        ack, code = await run_in_threadpool(_store_chunk, db, settings.recordings_dir, me, uid, index, data, digest)
    except _Error as e:
        return e.response()
    return JSONResponse(ack.model_dump(), status_code=code)


@participant_router.get("/{uid}", response_model=schemas.RecordingState)
async def recording_state(uid: Uid, me: Participant, db: DB):
    """The chunk indices stored so far, their bytes and whether the recording is complete."""
    def get():
        with db.read() as s:
            return _state(s, _recording(s, me, uid))
    try:
        return await run_in_threadpool(get)
    except _Error as e:
        return e.response()


def _complete(db: Database, root, me: CurrentSession, uid: str, body: schemas.RecordingComplete):
    want = body.sha256.lower()
    with db.read() as s:
        rec = _recording(s, me, uid)
        if rec.state == "complete":
            if rec.sha256 == want and rec.n_chunks == body.chunk_count:
                return schemas.RecordingCompleted(uid=uid, complete=True, bytes=rec.bytes, frames=rec.n_frames or 0)
            raise _Error(409, f"this recording was completed before with {rec.n_chunks} chunks and sha256 {rec.sha256}")
        chunks = store.stored_chunks(s, rec.id)
        rec_id, study_id = rec.id, rec.study_id
    have = {c.index for c in chunks}
    missing = sorted(set(range(body.chunk_count)) - have)
    if missing:
        raise _Error(409, f"{len(missing)} chunk(s) missing: {missing[:50]}", missing=missing)
    extra = sorted(have - set(range(body.chunk_count)))
    if extra:
        raise _Error(409, f"chunks beyond chunk_count {body.chunk_count} are stored: {extra[:50]}", extra=extra)
    directory = store.recording_dir(root, study_id, me.id, uid)
    digest = hashlib.sha256()
    for piece in store.read_video(directory, chunks):
        digest.update(piece)
    if digest.hexdigest() != want:
        raise _Error(409, f"the stored chunks' sha256 is {digest.hexdigest()}, not {want}", stored_sha256=digest.hexdigest())
    store.write_atomic(directory / store.TIMELINE_FILE, body.timeline.model_dump_json().encode())
    with db.write() as s:
        n = s.execute(update(models.Recording).where(models.Recording.id == rec_id,
                                                     models.Recording.state == "uploading").values(
            state="complete", sha256=want, n_frames=len(body.timeline.frames), timeline_file=store.TIMELINE_FILE,
            completed_at=models.utcnow())).rowcount
        rec = s.get(models.Recording, rec_id)
        if rec is None:
            raise _Error(410, "this recording was deleted")
        if not n and rec.sha256 != want:
            raise _Error(409, "this recording was completed concurrently with another sha256")
        total = rec.bytes
    store.remove_orphans(directory, {store.chunk_file(c.index, c.sha256) for c in chunks} | {store.TIMELINE_FILE})
    return schemas.RecordingCompleted(uid=uid, complete=True, bytes=total, frames=len(body.timeline.frames))


@participant_router.post("/{uid}/complete", response_model=schemas.RecordingCompleted,
                         responses={409: {"description": "chunks missing (listed in `missing`) or the sha256 differs"}})
async def complete_recording(uid: Uid, body: schemas.RecordingComplete, me: Participant, db: DB, request: Request):
    """Close the recording: chunks 0..chunk_count-1 must all be stored and their concatenation must
    have ``sha256``; the timeline (what was shown at each video frame) is stored with it. The same
    call again answers the same (idempotent)."""
    try:
        return await run_in_threadpool(_complete, db, request.app.state.settings.recordings_dir, me, uid, body)
    except _Error as e:
        return e.response()


# ---------------------------------------------------------------- researcher side


@router.get("/studies/{study_id}/recordings", response_model=list[schemas.RecordingOut])
def list_recordings(study_id: Id, researcher: Researcher, db: DB):
    """Every recording of the study (complete or still uploading); the videos come with the dataset export."""
    with db.read() as s:
        owned_study(s, researcher, study_id)
        recs = s.execute(select(models.Recording).where(models.Recording.study_id == study_id)
                         .order_by(models.Recording.session_id, models.Recording.id)).scalars().all()
        names = {r.id: name for name, r in store.dataset_entries(s, study_id)}
        return [schemas.RecordingOut(session_id=r.session_id, participant=names.get(r.id, store.participant_name(r.session_id)),
                                     uid=r.uid, bytes=r.bytes, chunks=r.n_chunks, complete=r.state == "complete",
                                     frames=r.n_frames, mime_type=r.mime_type, created_at=r.created_at,
                                     completed_at=r.completed_at) for r in recs]


def deletion_out(d: models.RecordingDeletion) -> schemas.RecordingDeletionOut:
    return schemas.RecordingDeletionOut(id=d.id, study_id=d.study_id, session_id=d.session_id, cause=d.cause,
                                        researcher_name=d.researcher_name, deleted_at=d.deleted_at, reason=d.reason,
                                        n_recordings=d.n_recordings, bytes=d.bytes)


@router.delete("/sessions/{session_id}/recordings", response_model=schemas.RecordingDeletionOut,
               responses={404: {"description": "no such session, or it has no recordings"}})
def delete_recordings(session_id: Id, researcher: Researcher, db: DB, request: Request,
                      reason: Annotated[str, Query(max_length=500, description="why (e.g. the participant asked)")] = ""):
    """Delete only this session's recordings (videos, timelines), e.g. when a participant asks;
    the gaze data stay. Audited (``GET /api/studies/{id}/recording-deletions``)."""
    with db.write() as s:
        owned_session(s, researcher, session_id)
        audit, dirs = store.delete_session_recordings(s, session_id, "request", researcher, reason)
        if audit is None:
            raise HTTPException(404, "this session has no recordings")
        s.flush()
        out = deletion_out(audit)
    store.remove_dirs(request.app.state.settings.recordings_dir, dirs)
    return out


@router.get("/studies/{study_id}/recording-deletions", response_model=list[schemas.RecordingDeletionOut])
def list_deletions(study_id: Id, researcher: Researcher, db: DB):
    """The audit of deleted recordings: withdrawals, deletions on request, retention."""
    with db.read() as s:
        owned_study(s, researcher, study_id)
        rows = s.execute(select(models.RecordingDeletion).where(models.RecordingDeletion.study_id == study_id)
                         .order_by(models.RecordingDeletion.id)).scalars().all()
        return [deletion_out(d) for d in rows]


@router.get("/studies/{study_id}/export/dataset", response_class=FileResponse,
            responses={200: {"content": {"application/zip": {}},
                             "description": "the dataset, layout version 1 (docs/study/recording.md)"}})
def export_dataset(study_id: Id, researcher: Researcher, db: DB, request: Request):
    """The study's complete recordings as a dataset: ``dataset.json`` plus, per participant,
    ``video.webm``, ``frames.csv``, ``events.csv``, ``screen.json``, ``device.json`` and
    ``consent.json``. Withdrawn sessions and deleted recordings are not in it."""
    root = request.app.state.settings.recordings_dir
    with db.read() as s:
        study = owned_study(s, researcher, study_id)
        entries = store.dataset_entries(s, study_id)
        chunks = {r.id: store.stored_chunks(s, r.id) for _, r in entries}
    tmp_dir = root / ".exports"
    tmp_dir.mkdir(parents=True, exist_ok=True)
    tmp = tempfile.NamedTemporaryFile(dir=tmp_dir, suffix=".zip", delete=False)  # noqa: SIM115 - removed after sending
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_STORED, allowZip64=True) as zf:
            store.write_dataset(zf, root, study, entries, chunks)
        tmp.close()
    except BaseException:
        tmp.close()
        FsPath(tmp.name).unlink(missing_ok=True)
        raise
    return FileResponse(tmp.name, media_type="application/zip", filename=f"study-{study_id}_dataset.zip",
                        background=BackgroundTask(FsPath(tmp.name).unlink, missing_ok=True))
