"""``/api/researchers``: who am I (accounts are created with ``webeyetrack admin create-researcher``)."""

from __future__ import annotations

from fastapi import APIRouter, Depends
from sqlalchemy import select
from webeyetrack.server import models, schemas
from webeyetrack.server.db import Database
from webeyetrack.server.routers.common import get_db
from webeyetrack.server.security import CurrentResearcher, require_researcher

router = APIRouter(prefix="/api/researchers", tags=["researchers"])


@router.get("/me", response_model=schemas.ResearcherOut)
def me(researcher: CurrentResearcher = Depends(require_researcher), db: Database = Depends(get_db)):
    with db.read() as s:
        r = s.execute(select(models.Researcher).where(models.Researcher.id == researcher.id)).scalar_one()
        return schemas.ResearcherOut(id=r.id, name=r.name, created_at=r.created_at)
