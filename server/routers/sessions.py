"""Researcher views of recorded sessions: lists, quality reports, PNG plots and exports."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Depends, HTTPException, Query, Request, Response
from sqlalchemy import delete, func, select
from webeyetrack.server import bids, export, models, plots, schemas
from webeyetrack.server import recordings as recording_store
from webeyetrack.server.data import (
    fixations_frame,
    markers_frame,
    samples_frame,
    stimulus_intervals,
    valid_mask,
)
from webeyetrack.server.db import Database
from webeyetrack.server.quality import stream_quality, validation_summary
from webeyetrack.server.routers import dashboard
from webeyetrack.server.routers.common import Id, get_db, owned_session, owned_study, recruitment
from webeyetrack.server.security import CurrentResearcher, require_researcher

router = APIRouter(prefix="/api", tags=["sessions"])
Researcher = Annotated[CurrentResearcher, Depends(require_researcher)]
DB = Annotated[Database, Depends(get_db)]
PNG = {200: {"content": {"image/png": {}}, "description": "PNG image"}}
FILES = {200: {"content": {"text/csv": {}, "application/vnd.apache.parquet": {}, "application/zip": {}}}}


def _counts(s, session_ids: list[int]) -> dict[int, tuple[int, int, int]]:
    out = {i: [0, 0, 0] for i in session_ids}
    if not session_ids:
        return {}
    rows = s.execute(select(models.IngestBatch.session_id, func.sum(models.IngestBatch.n_samples),
                            func.sum(models.IngestBatch.n_markers), func.count())
                     .where(models.IngestBatch.session_id.in_(session_ids))
                     .group_by(models.IngestBatch.session_id)).all()
    for sid, ns, nm, nb in rows:
        out[sid] = [int(ns or 0), int(nm or 0), int(nb)]
    return {k: tuple(v) for k, v in out.items()}


def _session_out(sess: models.StudySession, counts: tuple[int, int, int]) -> schemas.SessionOut:
    return schemas.SessionOut(id=sess.id, study_id=sess.study_id, status=sess.status, device=sess.device,
                              screen=sess.screen, gaze_source=sess.gaze_source, started_at=sess.started_at,
                              finished_at=sess.finished_at, url_params=sess.url_params or {},
                              n_samples=counts[0], n_markers=counts[1],
                              n_batches=counts[2])


@router.get("/studies/{study_id}/sessions", response_model=list[schemas.SessionOut])
def list_sessions(study_id: Id, researcher: Researcher, db: DB):
    with db.read() as s:
        owned_study(s, researcher, study_id)
        rows = s.execute(select(models.StudySession).where(models.StudySession.study_id == study_id)
                         .order_by(models.StudySession.id)).scalars().all()
        counts = _counts(s, [r.id for r in rows])
        return [_session_out(r, counts[r.id]) for r in rows]


@router.get("/sessions/{session_id}", response_model=schemas.SessionOut)
def get_session(session_id: Id, researcher: Researcher, db: DB):
    with db.read() as s:
        sess = owned_session(s, researcher, session_id)
        return _session_out(sess, _counts(s, [sess.id])[sess.id])


@router.delete("/sessions/{session_id}", response_model=schemas.WithdrawalOut,
               responses={200: {"description": "deleted; the audit record"}})
def delete_session(session_id: Id, researcher: Researcher, db: DB, request: Request,
                   reason: Annotated[str, Query(max_length=500, description="why (e.g. the participant withdrew)")] = ""):
    """Delete one session and everything recorded in it (samples, markers, fixations, batches,
    calibration and validation, and its webcam recordings on disk), for a participant who
    withdraws. The deletion is audited (``GET /api/studies/{id}/withdrawals``, and for recordings
    ``GET /api/studies/{id}/recording-deletions``); the session's token stops working (401)."""
    with db.write() as s:
        sess = owned_session(s, researcher, session_id)
        counts = {name: s.execute(select(func.count()).select_from(model).where(model.session_id == session_id))
                  .scalar_one() for name, model in (("n_samples", models.GazeSample), ("n_markers", models.Marker),
                                                    ("n_fixations", models.Fixation))}
        audit = models.Withdrawal(study_id=sess.study_id, session_id=sess.id, researcher_id=researcher.id,
                                  researcher_name=researcher.name, reason=reason.strip(),
                                  session_started_at=sess.started_at, deleted_at=models.utcnow(), **counts)
        s.add(audit)
        token_hash = sess.token_hash
        _, recording_dirs = recording_store.delete_session_recordings(s, session_id, "withdrawal", researcher,
                                                                      reason)
        for model in (models.GazeSample, models.Marker, models.Fixation, models.IngestBatch):
            s.execute(delete(model).where(model.session_id == session_id))
        s.delete(sess)
        s.flush()
        out = dashboard.withdrawal_out(audit)
    request.app.state.session_cache.drop(token_hash)
    recording_store.remove_dirs(request.app.state.settings.recordings_dir, recording_dirs)  # after the commit
    return out


def _context(db: Database, researcher: CurrentResearcher, session_id: int):
    with db.read() as s:
        sess = owned_session(s, researcher, session_id)
        study = s.get(models.Study, sess.study_id)
        stimuli = {st.id: (st.name, st.file_name) for st in study.stimuli}
        return sess, study, stimuli


@router.get("/sessions/{session_id}/report", response_model=schemas.QualityReport)
def quality_report(session_id: Id, researcher: Researcher, db: DB):
    sess, study, stimuli = _context(db, researcher, session_id)
    smp = samples_frame(db, [session_id])
    mk = markers_frame(db, [session_id])
    q = stream_quality(smp["t_ms"].to_numpy(), valid_mask(smp).to_numpy())
    val = (validation_summary(sess.validation, sess.screen, study.screen.get("viewing_distance_cm", 60.0))
           if sess.validation else None)
    plot_urls = {"timeline": f"/api/sessions/{session_id}/plots/timeline.png"}
    if val is not None:
        plot_urls["validation"] = f"/api/sessions/{session_id}/plots/validation.png"
    for sid in sorted({i for i, _, _ in stimulus_intervals(mk)}):
        plot_urls[f"heatmap_{sid}"] = f"/api/sessions/{session_id}/plots/heatmap.png?stimulus_id={sid}"
    return schemas.QualityReport(
        session_id=session_id, n_samples=q.n_samples, n_valid_samples=q.n_valid, data_loss_pct=q.data_loss_pct,
        duration_s=q.duration_s, effective_sampling_rate_hz=q.effective_rate_hz,
        median_interval_ms=q.median_interval_ms, n_markers=len(mk), validation=val, plots=plot_urls,
    )


@router.get("/sessions/{session_id}/plots/{kind}.png", response_class=Response, responses=PNG)
def plot(session_id: Id, kind: Literal["validation", "timeline", "heatmap"], researcher: Researcher, db: DB,
         request: Request, stimulus_id: Annotated[int | None, Query(ge=0, le=2**31 - 1)] = None):
    sess, study, stimuli = _context(db, researcher, session_id)
    if kind == "validation":
        if not sess.validation:
            raise HTTPException(404, "this session has no validation result")
        summary = validation_summary(sess.validation, sess.screen, study.screen.get("viewing_distance_cm", 60.0))
        png = plots.validation_png(summary, sess.validation)
    elif kind == "timeline":
        smp = samples_frame(db, [session_id])
        png = plots.timeline_png(smp, markers_frame(db, [session_id]), valid_mask(smp))
    else:
        if stimulus_id is None or stimulus_id not in stimuli:
            raise HTTPException(404, "stimulus_id must name a stimulus of this study")
        smp = samples_frame(db, [session_id])
        smp = smp[valid_mask(smp)]
        t = smp["t_ms"].to_numpy()
        inside = t < 0  # all False
        for sid, t0, t1 in stimulus_intervals(markers_frame(db, [session_id])):
            if sid == stimulus_id:
                inside |= (t >= t0) & (t < t1)
        name, file_name = stimuli[stimulus_id]
        image = request.app.state.settings.stimuli_dir / file_name if file_name else None
        png = plots.heatmap_png(smp.loc[inside, ["x", "y"]].to_numpy(), f"Gaze on '{name}'", sess.screen, image)
    return Response(png, media_type="image/png", headers={"Cache-Control": "no-store"})


def _export(study: dict, sessions: list[models.StudySession], db: Database, fmt: str,
            table: str, stem: str) -> Response:
    ids = [x.id for x in sessions]
    if fmt == "bids":
        default_d = study["screen"].get("viewing_distance_cm", 60.0)
        rec = study["recruitment"]
        info = [{"id": x.id, "status": x.status, "screen": x.screen, "gaze_source": x.gaze_source,
                 "started_at": x.started_at.isoformat() if x.started_at else None, "calibration": x.calibration,
                 "validation": (validation_summary(x.validation, x.screen, default_d).model_dump()
                                if x.validation else None),
                 "participant": {**{p: (x.url_params or {}).get(p) for p in rec["url_params"]},
                                 "redirect_url": export.redirect_for(x.status, rec, x.url_params or {})}}
                for x in sessions]
        body = bids.bids_zip(study, info, samples_frame(db, ids), markers_frame(db, ids), fixations_frame(db, ids))
        return _file(body, "application/zip", f"{stem}_bids.zip")
    if table == "samples":
        df = export.add_pixels(samples_frame(db, ids), {x.id: x.screen for x in sessions})
    elif table == "fixations":
        df = fixations_frame(db, ids)
    elif table == "sessions":
        df = export.sessions_frame([{"id": x.id, "status": x.status, "started_at": x.started_at,
                                     "finished_at": x.finished_at, "gaze_source": x.gaze_source, "screen": x.screen,
                                     "url_params": x.url_params} for x in sessions], study["recruitment"])
    else:
        df = markers_frame(db, ids)
    if fmt == "csv":
        return _file(export.to_csv(df), "text/csv", f"{stem}_{table}.csv")
    docs = {"samples": export.SAMPLE_COLUMN_DOCS, "markers": export.MARKER_COLUMN_DOCS,
            "fixations": export.FIXATION_COLUMN_DOCS, "sessions": export.SESSION_COLUMN_DOCS}[table]
    return _file(export.to_parquet(df, {"study": study["name"], "columns": docs}),
                 "application/vnd.apache.parquet", f"{stem}_{table}.parquet")


def _file(body: bytes, media_type: str, name: str) -> Response:
    return Response(body, media_type=media_type, headers={"Content-Disposition": f'attachment; filename="{name}"'})


Fmt = Literal["csv", "parquet", "bids"]
Table = Annotated[Literal["samples", "markers", "fixations", "sessions"], Query(description="csv/parquet: which table")]


@router.get("/sessions/{session_id}/export/{fmt}", response_class=Response, responses=FILES)
def export_session(session_id: Id, fmt: Fmt, researcher: Researcher, db: DB, table: Table = "samples"):
    sess, study, stimuli = _context(db, researcher, session_id)
    return _export(_study_info(study, stimuli, researcher), [sess], db, fmt, table, f"session-{session_id}")


@router.get("/studies/{study_id}/export/{fmt}", response_class=Response, responses=FILES)
def export_study(study_id: Id, fmt: Fmt, researcher: Researcher, db: DB, table: Table = "samples"):
    with db.read() as s:
        study = owned_study(s, researcher, study_id)
        sessions = s.execute(select(models.StudySession).where(models.StudySession.study_id == study_id)
                             .order_by(models.StudySession.id)).scalars().all()
        info = _study_info(study, {st.id: (st.name, st.file_name) for st in study.stimuli}, researcher)
    return _export(info, list(sessions), db, fmt, table, f"study-{study_id}")


def _study_info(study: models.Study, stimuli: dict, researcher: CurrentResearcher) -> dict:
    return {"name": study.name, "description": study.description, "screen": study.screen,
            "stimuli": {sid: name for sid, (name, _f) in stimuli.items()}, "researcher": researcher.name,
            "recruitment": recruitment(study).model_dump()}
