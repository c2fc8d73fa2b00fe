"""Helpers shared by the routers: ownership checks and ORM -> wire conversion."""

from __future__ import annotations

from typing import Annotated

from fastapi import HTTPException, Path, Request
from sqlalchemy import func, select
from sqlalchemy.orm import Session, selectinload
from webeyetrack.server import models, schemas
from webeyetrack.server.db import Database
from webeyetrack.server.security import CurrentResearcher

#: A database id in a URL: the columns are 32-bit integers, so anything larger cannot exist (422
#: instead of an overflow deep in the database driver).
Id = Annotated[int, Path(ge=0, le=2**31 - 1)]


async def get_db(request: Request) -> Database:
    return request.app.state.db


def owned_study(s: Session, researcher: CurrentResearcher, study_id: int) -> models.Study:
    """The study if this researcher owns it; 404 otherwise (no hint that it exists)."""
    study = s.execute(
        select(models.Study).options(selectinload(models.Study.stimuli)).where(
            models.Study.id == study_id, models.Study.researcher_id == researcher.id
        )
    ).scalar_one_or_none()
    if study is None:
        raise HTTPException(404, "study not found")
    return study


def owned_session(s: Session, researcher: CurrentResearcher, session_id: int) -> models.StudySession:
    row = s.execute(
        select(models.StudySession).join(models.Study).where(
            models.StudySession.id == session_id, models.Study.researcher_id == researcher.id
        )
    ).scalar_one_or_none()
    if row is None:
        raise HTTPException(404, "session not found")
    return row


def stimulus_out(st: models.Stimulus) -> schemas.StimulusOut:
    return schemas.StimulusOut(
        id=st.id, position=st.position, name=st.name, kind=st.kind, url=st.url, width_px=st.width_px,
        height_px=st.height_px, duration_ms=st.duration_ms, content_type=st.content_type,
    )


def recruitment(study: models.Study) -> schemas.RecruitmentSettings:
    """The study's recruitment settings (studies stored before they existed get the defaults)."""
    return schemas.RecruitmentSettings(**(study.recruitment or {}))


def study_out(s: Session, study: models.Study) -> schemas.StudyOut:
    n = s.execute(select(func.count()).select_from(models.StudySession).where(
        models.StudySession.study_id == study.id)).scalar_one()
    return schemas.StudyOut(
        id=study.id, name=study.name, description=study.description, consent_text=study.consent_text,
        screen=schemas.ScreenSettings(**study.screen), calibration=schemas.CalibrationSettings(**study.calibration),
        recruitment=recruitment(study), exclusion=schemas.ExclusionSettings(**(study.exclusion or {})),
        recording=schemas.RecordingSettings(**(study.recording or {})),
        created_at=study.created_at, stimuli=[stimulus_out(x) for x in study.stimuli], n_sessions=n,
    )
