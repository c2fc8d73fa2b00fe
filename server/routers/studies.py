"""``/api/studies``: a researcher's studies, their stimuli and participant links."""

from __future__ import annotations

import io
import secrets
import shutil
from typing import Annotated

from fastapi import APIRouter, Depends, File, Form, HTTPException, Request, Response, UploadFile
from fastapi.responses import FileResponse
from sqlalchemy import func, select
from webeyetrack.server import models, schemas
from webeyetrack.server.db import Database
from webeyetrack.server.routers.common import Id, get_db, owned_study, stimulus_out, study_out
from webeyetrack.server.security import (
    LINK_PREFIX,
    CurrentResearcher,
    hash_token,
    new_token,
    require_researcher,
)

router = APIRouter(prefix="/api/studies", tags=["studies"])
Researcher = Annotated[CurrentResearcher, Depends(require_researcher)]
DB = Annotated[Database, Depends(get_db)]

IMAGE_TYPES = {"PNG": ("image/png", ".png"), "JPEG": ("image/jpeg", ".jpg"), "WEBP": ("image/webp", ".webp")}


@router.get("", response_model=list[schemas.StudyOut])
def list_studies(researcher: Researcher, db: DB):
    with db.read() as s:
        ids = s.execute(select(models.Study.id).where(models.Study.researcher_id == researcher.id)
                        .order_by(models.Study.id)).scalars().all()
        return [study_out(s, owned_study(s, researcher, i)) for i in ids]


@router.post("", response_model=schemas.StudyOut, status_code=201)
def create_study(body: schemas.StudyCreate, researcher: Researcher, db: DB):
    with db.write() as s:
        study = models.Study(
            researcher_id=researcher.id, name=body.name, description=body.description,
            consent_text=body.consent_text, screen=body.screen.model_dump(),
            calibration=body.calibration.model_dump(), recruitment=body.recruitment.model_dump(),
            exclusion=body.exclusion.model_dump(), recording=body.recording.model_dump(),
        )
        s.add(study)
        s.flush()
        study_id = study.id
    with db.read() as s:
        return study_out(s, owned_study(s, researcher, study_id))


@router.get("/{study_id}", response_model=schemas.StudyOut)
def get_study(study_id: Id, researcher: Researcher, db: DB):
    with db.read() as s:
        return study_out(s, owned_study(s, researcher, study_id))


@router.patch("/{study_id}", response_model=schemas.StudyOut)
def update_study(study_id: Id, body: schemas.StudyUpdate, researcher: Researcher, db: DB):
    with db.write() as s:
        study = owned_study(s, researcher, study_id)
        for field in ("name", "description", "consent_text"):
            value = getattr(body, field)
            if value is not None:
                setattr(study, field, value)
        if body.screen is not None:
            study.screen = body.screen.model_dump()
        if body.calibration is not None:
            study.calibration = body.calibration.model_dump()
        if body.recruitment is not None:
            study.recruitment = body.recruitment.model_dump()
        if body.exclusion is not None:
            study.exclusion = body.exclusion.model_dump()
        if body.recording is not None:
            study.recording = body.recording.model_dump()
    with db.read() as s:
        return study_out(s, owned_study(s, researcher, study_id))


@router.delete("/{study_id}", status_code=204)
def delete_study(study_id: Id, researcher: Researcher, db: DB, request: Request):
    with db.write() as s:
        study = owned_study(s, researcher, study_id)
        files = [st.file_name for st in study.stimuli if st.file_name]
        s.delete(study)
    request.app.state.session_cache.clear()  # its sessions' tokens must stop authenticating
    for name in files:
        (request.app.state.settings.stimuli_dir / name).unlink(missing_ok=True)
    shutil.rmtree(request.app.state.settings.recordings_dir / str(study_id), ignore_errors=True)  # its videos
    return Response(status_code=204)


# ---------------------------------------------------------------- stimuli


def _next_position(s, study_id: int) -> int:
    return int(s.execute(select(func.coalesce(func.max(models.Stimulus.position), -1))
                         .where(models.Stimulus.study_id == study_id)).scalar_one()) + 1


@router.post("/{study_id}/stimuli", response_model=schemas.StimulusOut, status_code=201)
def add_url_stimulus(study_id: Id, body: schemas.StimulusUrlCreate, researcher: Researcher, db: DB):
    with db.write() as s:
        owned_study(s, researcher, study_id)
        st = models.Stimulus(study_id=study_id, position=_next_position(s, study_id), name=body.name, kind="url",
                             url=str(body.url), duration_ms=body.duration_ms)
        s.add(st)
        s.flush()
        return stimulus_out(st)


@router.post("/{study_id}/stimuli/upload", response_model=schemas.StimulusOut, status_code=201)
def upload_image_stimulus(
    study_id: Id,
    researcher: Researcher,
    db: DB,
    request: Request,
    image: UploadFile = File(description="PNG, JPEG or WebP"),
    name: str = Form(min_length=1, max_length=200),
    duration_ms: int = Form(default=5000, ge=100, le=600_000),
):
    from PIL import Image, UnidentifiedImageError

    settings = request.app.state.settings
    data = image.file.read(settings.max_image_bytes + 1)
    if len(data) > settings.max_image_bytes:
        raise HTTPException(413, f"image larger than {settings.max_image_bytes} bytes")
    try:
        with Image.open(io.BytesIO(data)) as im:
            fmt, (w, h) = im.format, im.size
            if w * h > settings.max_image_pixels:
                raise HTTPException(413, f"image has {w * h} pixels, more than {settings.max_image_pixels}")
            im.verify()
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError, Image.DecompressionBombError) as exc:
        raise HTTPException(422, "not a readable image") from exc
    if fmt not in IMAGE_TYPES:
        raise HTTPException(415, f"image format {fmt} not accepted (PNG, JPEG or WebP)")
    content_type, ext = IMAGE_TYPES[fmt]
    with db.write() as s:
        owned_study(s, researcher, study_id)
        file_name = secrets.token_hex(16) + ext
        settings.stimuli_dir.mkdir(parents=True, exist_ok=True)
        (settings.stimuli_dir / file_name).write_bytes(data)
        st = models.Stimulus(study_id=study_id, position=_next_position(s, study_id), name=name, kind="image",
                             file_name=file_name, content_type=content_type, width_px=w, height_px=h,
                             duration_ms=duration_ms)
        s.add(st)
        s.flush()
        return stimulus_out(st)


@router.get("/{study_id}/stimuli/{stimulus_id}/image", response_class=FileResponse,
            responses={200: {"content": {"image/png": {}, "image/jpeg": {}, "image/webp": {}}}})
def get_stimulus_image(study_id: Id, stimulus_id: Id, researcher: Researcher, db: DB, request: Request):
    with db.read() as s:
        study = owned_study(s, researcher, study_id)
        st = next((x for x in study.stimuli if x.id == stimulus_id and x.file_name), None)
    if st is None:
        raise HTTPException(404, "image stimulus not found")
    return FileResponse(request.app.state.settings.stimuli_dir / st.file_name, media_type=st.content_type)


@router.delete("/{study_id}/stimuli/{stimulus_id}", status_code=204)
def delete_stimulus(study_id: Id, stimulus_id: Id, researcher: Researcher, db: DB, request: Request):
    with db.write() as s:
        study = owned_study(s, researcher, study_id)
        st = next((x for x in study.stimuli if x.id == stimulus_id), None)
        if st is None:
            raise HTTPException(404, "stimulus not found")
        file_name = st.file_name
        s.delete(st)
    if file_name:
        (request.app.state.settings.stimuli_dir / file_name).unlink(missing_ok=True)
    return Response(status_code=204)


# ---------------------------------------------------------------- participant links


@router.post("/{study_id}/links", response_model=list[schemas.LinkCreated], status_code=201)
def create_links(study_id: Id, body: schemas.LinkCreate, researcher: Researcher, db: DB, request: Request):
    """Create participant links. Each token is returned once; the server keeps only its hash."""
    base = (request.app.state.settings.public_base_url or str(request.base_url)).rstrip("/")
    out = []
    with db.write() as s:
        owned_study(s, researcher, study_id)
        for _ in range(body.count):
            token = new_token(LINK_PREFIX)
            link = models.ParticipantLink(study_id=study_id, token_hash=hash_token(token), label=body.label,
                                          max_sessions=body.max_sessions)
            s.add(link)
            s.flush()
            out.append(schemas.LinkCreated(id=link.id, token=token, url=f"{base}/study/#{token}",
                                           max_sessions=link.max_sessions, label=link.label))
    return out


@router.get("/{study_id}/links", response_model=list[schemas.LinkOut])
def list_links(study_id: Id, researcher: Researcher, db: DB):
    with db.read() as s:
        owned_study(s, researcher, study_id)
        links = s.execute(select(models.ParticipantLink).where(models.ParticipantLink.study_id == study_id)
                          .order_by(models.ParticipantLink.id)).scalars().all()
        return [schemas.LinkOut(id=x.id, label=x.label, max_sessions=x.max_sessions,
                                sessions_started=x.sessions_started, revoked=x.revoked, created_at=x.created_at)
                for x in links]


@router.delete("/{study_id}/links/{link_id}", status_code=204)
def revoke_link(study_id: Id, link_id: Id, researcher: Researcher, db: DB):
    with db.write() as s:
        owned_study(s, researcher, study_id)
        link = s.get(models.ParticipantLink, link_id)
        if link is None or link.study_id != study_id:
            raise HTTPException(404, "link not found")
        link.revoked = True
    return Response(status_code=204)
