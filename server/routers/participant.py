"""``/api/participant``: what a participant's browser may do.

* With a link token (in the JSON body, never the URL): read the study's public texts, and start a
  session after consenting (bounded by the link's ``max_sessions``).
* With the session token returned then: append calibration/validation results, upload batches of
  gaze samples and markers, fetch the study's image stimuli, finish. Nothing else: no endpoint
  here returns stored gaze data, and every write goes to the token's own session.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Request, Response
from fastapi.responses import FileResponse, JSONResponse
from sqlalchemy import select, update
from webeyetrack.server import models, schemas
from webeyetrack.server.db import Database
from webeyetrack.server.ingest import BatchConflict, SessionClosed, SessionGone
from webeyetrack.server.quality import validation_summary
from webeyetrack.server.routers.common import Id, get_db, recruitment, stimulus_out
from webeyetrack.server.security import (
    SESSION_PREFIX,
    CurrentSession,
    client_address,
    hash_token,
    new_token,
    require_session,
)

router = APIRouter(prefix="/api/participant", tags=["participant"])
DB = Annotated[Database, Depends(get_db)]
Participant = Annotated[CurrentSession, Depends(require_session)]


def _client_key(request: Request) -> str:
    return client_address(request, request.app.state.settings.trusted_proxies)


def _link(s, token: str) -> models.ParticipantLink:
    link = s.execute(select(models.ParticipantLink).where(
        models.ParticipantLink.token_hash == hash_token(token))).scalar_one_or_none()
    if link is None or link.revoked:
        raise HTTPException(404, "unknown or revoked link")
    return link


def _public(study: models.Study, isolation: str) -> schemas.PublicStudy:
    own_stimuli = all(st.kind != "url" for st in study.stimuli)  # no URL stimulus from elsewhere
    return schemas.PublicStudy(name=study.name, description=study.description, consent_text=study.consent_text,
                               screen=schemas.ScreenSettings(**study.screen),
                               calibration=schemas.CalibrationSettings(**study.calibration),
                               url_params=recruitment(study).url_params,
                               recording=_public_recording(study),
                               isolated_page=isolation != "off" and own_stimuli)


def _public_recording(study: models.Study) -> schemas.PublicRecording:
    cfg = schemas.RecordingSettings(**(study.recording or {}))
    return schemas.PublicRecording(enabled=cfg.enabled, consent_text=cfg.consent_text if cfg.enabled else "",
                                   tasks=cfg.tasks if cfg.enabled else [])


@router.post("/study", response_model=schemas.PublicStudy)
def study_for_link(body: schemas.LinkToken, db: DB, request: Request):
    """The texts a participant sees before consenting (name, description, consent text)."""
    if not request.app.state.link_limiter.allow(_client_key(request), 0.2):
        raise HTTPException(429, "too many requests", headers={"Retry-After": "5"})
    with db.read() as s:
        link = _link(s, body.link_token)
        return _public(s.get(models.Study, link.study_id), request.app.state.settings.cross_origin_isolation)


@router.post("/sessions", response_model=schemas.SessionCreated, status_code=201)
def start_session(body: schemas.SessionCreate, db: DB, request: Request):
    if not request.app.state.link_limiter.allow(_client_key(request)):
        raise HTTPException(429, "too many new sessions from this address", headers={"Retry-After": "5"})
    token = new_token(SESSION_PREFIX)
    with db.write() as s:
        link = _link(s, body.link_token)
        # Atomic "take one slot" so that concurrent starts cannot exceed max_sessions.
        taken = s.execute(
            update(models.ParticipantLink)
            .where(models.ParticipantLink.id == link.id,
                   models.ParticipantLink.sessions_started < models.ParticipantLink.max_sessions)
            .values(sessions_started=models.ParticipantLink.sessions_started + 1)
        ).rowcount
        if not taken:
            raise HTTPException(409, "this link has already been used")
        study = s.get(models.Study, link.study_id)
        rec = recruitment(study)
        kept = {k: v for k, v in body.url_params.items() if k in rec.url_params}  # nothing else of the URL
        s.add(models.StudySession(
            study_id=study.id, link_id=link.id, token_hash=hash_token(token), device=body.device.model_dump(),
            screen=body.screen.model_dump(), gaze_source=body.gaze_source, url_params=kept,
        ))
        return schemas.SessionCreated(session_token=token,
                                      study=_public(study, request.app.state.settings.cross_origin_isolation),
                                      stimuli=[stimulus_out(x) for x in study.stimuli],
                                      completion_url=schemas.fill_redirect(rec.completion_url, kept),
                                      abort_url=schemas.fill_redirect(rec.abort_url, kept))


def _set(db: Database, me: CurrentSession, **values) -> None:
    """Update this session while it is still open: 409 once finished, 410 once deleted."""
    with db.write() as s:
        n = s.execute(update(models.StudySession).where(
            models.StudySession.id == me.id, models.StudySession.status == "started").values(**values)).rowcount
        gone = not n and s.get(models.StudySession, me.id) is None
    if gone:
        raise HTTPException(410, "this session no longer exists")
    if not n:
        raise HTTPException(409, "this session is finished; it accepts no more data")


@router.post("/session/calibration", status_code=204)
def post_calibration(body: schemas.CalibrationResult, me: Participant, db: DB):
    _set(db, me, calibration=body.model_dump())
    return Response(status_code=204)


@router.post("/session/validation", response_model=schemas.ValidationSummary)
def post_validation(body: schemas.ValidationResult, me: Participant, db: DB):
    """Store the raw validation gaze and return this session's own accuracy/precision, so the page
    can offer a re-calibration when it is worse than the study's ``max_accuracy_deg``."""
    with db.read() as s:
        sess = s.get(models.StudySession, me.id)
        study = s.get(models.Study, me.study_id)
        if sess is None or study is None:
            raise HTTPException(410, "this session no longer exists")
        screen, distance = sess.screen, study.screen.get("viewing_distance_cm", 60.0)
    data = body.model_dump()
    _set(db, me, validation=data)
    return validation_summary(data, screen, distance)


@router.post("/session/batches", response_model=schemas.BatchAck, status_code=201,
             responses={200: {"model": schemas.BatchAck, "description": "a retry of a stored batch (duplicate)"},
                        409: {"description": "same seq stored before with different content"}})
async def post_batch(body: schemas.BatchIn, me: Participant, request: Request):
    """Store one batch exactly once. Retrying an acknowledged batch is safe (``duplicate: true``)."""
    try:
        ack = await request.app.state.ingest_writer.submit(me.id, body)
    except (BatchConflict, SessionClosed) as exc:
        raise HTTPException(409, str(exc)) from None
    except SessionGone:
        request.app.state.session_cache.drop(me.token_hash)
        raise HTTPException(410, "this session no longer exists") from None
    # JSONResponse directly: the ack is built by us, re-validating it per request costs throughput
    return JSONResponse(ack.model_dump(), status_code=200 if ack.duplicate else 201)


@router.post("/session/finish", status_code=204, responses={409: {"description": "finished before"}})
def finish(body: schemas.SessionFinish, me: Participant, db: DB):
    """End the session (``completed`` or ``aborted``), once: afterwards it accepts no more data."""
    _set(db, me, status=body.status, finished_at=models.utcnow())
    return Response(status_code=204)


@router.get("/stimuli/{stimulus_id}/image", response_class=FileResponse,
            responses={200: {"content": {"image/png": {}, "image/jpeg": {}, "image/webp": {}}}})
def stimulus_image(stimulus_id: Id, me: Participant, db: DB, request: Request):
    """An image stimulus of this session's own study."""
    with db.read() as s:
        st = s.get(models.Stimulus, stimulus_id)
    if st is None or st.study_id != me.study_id or not st.file_name:
        raise HTTPException(404, "image stimulus not found")
    return FileResponse(request.app.state.settings.stimuli_dir / st.file_name, media_type=st.content_type)
