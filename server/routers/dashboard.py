"""The study dashboard: per session quality (validation accuracy and precision, data loss,
effective rate) with the study's exclusion flag, pooled heatmaps over the included sessions, and
the withdrawal audit. Deleting a session is ``DELETE /api/sessions/{id}`` (``sessions`` router)."""

from __future__ import annotations

from typing import Annotated

import numpy as np
from fastapi import APIRouter, Depends, HTTPException, Query, Request, Response
from sqlalchemy import and_, case, func, select
from webeyetrack.server import models, plots, schemas
from webeyetrack.server.data import markers_frame, samples_frame, stimulus_intervals, valid_mask
from webeyetrack.server.db import Database
from webeyetrack.server.quality import exclusion_reasons, validation_summary
from webeyetrack.server.routers.common import Id, get_db, owned_study
from webeyetrack.server.security import CurrentResearcher, require_researcher

router = APIRouter(prefix="/api/studies", tags=["dashboard"])
Researcher = Annotated[CurrentResearcher, Depends(require_researcher)]
DB = Annotated[Database, Depends(get_db)]
PNG = {200: {"content": {"image/png": {}}, "description": "PNG image"}}


def _stream_stats(s, session_ids: list[int]) -> dict[int, tuple[int, int, float | None, float | None]]:
    """(samples, valid samples, first t_ms, last t_ms) per session, aggregated in the database."""
    if not session_ids:
        return {}
    g = models.GazeSample
    valid = case((and_(g.state == "ok", g.x.is_not(None), g.y.is_not(None)), 1), else_=0)
    rows = s.execute(select(g.session_id, func.count(), func.sum(valid), func.min(g.t_ms), func.max(g.t_ms))
                     .where(g.session_id.in_(session_ids)).group_by(g.session_id)).all()
    return {sid: (int(n), int(v or 0), t0, t1) for sid, n, v, t0, t1 in rows}


def quality_rows(s, study: models.Study) -> list[schemas.SessionQuality]:
    ex = schemas.ExclusionSettings(**(study.exclusion or {}))
    sessions = s.execute(select(models.StudySession).where(models.StudySession.study_id == study.id)
                         .order_by(models.StudySession.id)).scalars().all()
    stats = _stream_stats(s, [x.id for x in sessions])
    default_d = study.screen.get("viewing_distance_cm", 60.0)
    out = []
    for x in sessions:
        n, n_valid, t0, t1 = stats.get(x.id, (0, 0, None, None))
        duration = (t1 - t0) / 1000.0 if n > 1 else None
        v = validation_summary(x.validation, x.screen, default_d) if x.validation else None
        q = {"status": x.status, "has_validation": v is not None,
             "accuracy_deg": v.accuracy_deg if v else None, "precision_rms_s2s_deg": v.precision_rms_s2s_deg if v else None,
             "data_loss_pct": 100.0 * (n - n_valid) / n if n else None,
             "effective_sampling_rate_hz": n_valid / duration if duration else None}
        reasons = exclusion_reasons(q, ex)
        out.append(schemas.SessionQuality(
            id=x.id, status=x.status, started_at=x.started_at, finished_at=x.finished_at, gaze_source=x.gaze_source,
            url_params=x.url_params or {}, n_samples=n, n_valid_samples=n_valid, duration_s=duration,
            data_loss_pct=q["data_loss_pct"], effective_sampling_rate_hz=q["effective_sampling_rate_hz"],
            accuracy_deg=q["accuracy_deg"], precision_rms_s2s_deg=q["precision_rms_s2s_deg"],
            precision_sd_deg=v.precision_sd_deg if v else None, screen_size_assumed=v.screen_size_assumed if v else None,
            excluded=bool(reasons), exclusion_reasons=reasons))
    return out


def withdrawal_out(w: models.Withdrawal) -> schemas.WithdrawalOut:
    return schemas.WithdrawalOut(id=w.id, study_id=w.study_id, session_id=w.session_id,
                                 researcher_name=w.researcher_name, deleted_at=w.deleted_at, reason=w.reason,
                                 session_started_at=w.session_started_at, n_samples=w.n_samples,
                                 n_markers=w.n_markers, n_fixations=w.n_fixations)


@router.get("/{study_id}/dashboard", response_model=schemas.StudyDashboard)
def dashboard(study_id: Id, researcher: Researcher, db: DB):
    """Every session with its quality figures and exclusion flag (the study's ``exclusion``
    thresholds), pooled heatmap URLs per stimulus, and the withdrawal audit."""
    with db.read() as s:
        study = owned_study(s, researcher, study_id)
        rows = quality_rows(s, study)
        withdrawals = s.execute(select(models.Withdrawal).where(models.Withdrawal.study_id == study_id)
                                .order_by(models.Withdrawal.id)).scalars().all()
        return schemas.StudyDashboard(
            study_id=study_id, exclusion=schemas.ExclusionSettings(**(study.exclusion or {})), sessions=rows,
            n_included=sum(not r.excluded for r in rows),
            heatmaps={str(st.id): f"/api/studies/{study_id}/plots/heatmap.png?stimulus_id={st.id}" for st in study.stimuli},
            withdrawals=[withdrawal_out(w) for w in withdrawals])


def _to_image(xy: np.ndarray, img_w: int, img_h: int, scr_w: int, scr_h: int) -> np.ndarray:
    """Screen-normalised gaze -> image-normalised ([-0.5, 0.5] over the image as it was shown,
    ``object-fit: contain`` in the stimulus area), so sessions with other window shapes pool."""
    left, right, top, bottom = plots.contain_rect(img_w, img_h, scr_w, scr_h)
    return np.column_stack([(xy[:, 0] - left) / (right - left) - 0.5, (xy[:, 1] - top) / (bottom - top) - 0.5])


@router.get("/{study_id}/plots/heatmap.png", response_class=Response, responses=PNG)
def pooled_heatmap(study_id: Id, researcher: Researcher, db: DB, request: Request,
                   stimulus_id: Annotated[int, Query(ge=0, le=2**31 - 1)]):
    """Gaze on one stimulus pooled over the study's included sessions (not excluded by the thresholds)."""
    with db.read() as s:
        study = owned_study(s, researcher, study_id)
        stim = next((st for st in study.stimuli if st.id == stimulus_id), None)
        if stim is None:
            raise HTTPException(404, "stimulus_id must name a stimulus of this study")
        rows = quality_rows(s, study)
        included = [r.id for r in rows if not r.excluded]
        screens = {x.id: x.screen for x in s.execute(select(models.StudySession).where(
            models.StudySession.id.in_(included))).scalars()}
    image = request.app.state.settings.stimuli_dir / stim.file_name if stim.file_name else None
    as_image = image is not None and stim.width_px and stim.height_px
    smp = samples_frame(db, included)
    mk = markers_frame(db, included)
    parts = []
    for sid in included:
        ss = smp[(smp["session_id"] == sid)]
        ss = ss[valid_mask(ss)]
        t = ss["t_ms"].to_numpy()
        inside = np.zeros(len(t), bool)
        for st_id, t0, t1 in stimulus_intervals(mk[mk["session_id"] == sid]):
            if st_id == stimulus_id:
                inside |= (t >= t0) & (t < t1)
        xy = ss.loc[inside, ["x", "y"]].to_numpy(dtype=float)
        if as_image and len(xy):
            sc = screens[sid]
            xy = _to_image(xy, stim.width_px, stim.height_px, int(sc.get("width_px", 1920)), int(sc.get("height_px", 1080)))
        parts.append(xy)
    xy = np.concatenate(parts) if parts else np.zeros((0, 2))
    if as_image:
        frame = {"width_px": stim.width_px, "height_px": stim.height_px}
    else:
        ws = [sc.get("width_px", 1920) for sc in screens.values()] or [1920]
        hs = [sc.get("height_px", 1080) for sc in screens.values()] or [1080]
        frame = {"width_px": int(np.median(ws)), "height_px": int(np.median(hs))}
    title = f"'{stim.name}': {len(included)} included session(s)"
    png = plots.heatmap_png(xy, title, frame, image if as_image else None)
    return Response(png, media_type="image/png", headers={
        "Cache-Control": "no-store", "X-Gaze-Samples": str(len(xy)), "X-Sessions": ",".join(map(str, included))})


@router.get("/{study_id}/withdrawals", response_model=list[schemas.WithdrawalOut])
def list_withdrawals(study_id: Id, researcher: Researcher, db: DB):
    """The audit of this study's deleted sessions."""
    with db.read() as s:
        owned_study(s, researcher, study_id)
        return [withdrawal_out(w) for w in s.execute(select(models.Withdrawal).where(
            models.Withdrawal.study_id == study_id).order_by(models.Withdrawal.id)).scalars()]
