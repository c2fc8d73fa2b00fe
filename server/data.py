"""Read a session's stored samples and markers into pandas tables (for reports and exports)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pandas is imported where used: it costs ~0.5 s of server start-up
    import pandas as pd

from sqlalchemy import select
from webeyetrack.server import models
from webeyetrack.server.db import Database

HEAD_COLUMNS = ["head_yaw_deg", "head_pitch_deg", "head_roll_deg", "head_x_cm", "head_y_cm", "head_z_cm"]
SAMPLE_COLUMNS = ["t_ms", "x", "y", "state", "fixation_id", "confidence", "distance_cm", *HEAD_COLUMNS, "seq", "idx"]
MARKER_COLUMNS = ["t_ms", "kind", "stimulus_id", "label", "seq", "idx"]
FIXATION_COLUMNS = ["fixation_id", "onset_ms", "duration_ms", "x", "y", "n_samples", "seq", "idx"]


def _frame(db: Database, model, columns: list[str], session_ids: list[int]) -> pd.DataFrame:
    import pandas as pd

    cols = [model.session_id] + [getattr(model, c) for c in columns]
    t = model.onset_ms if model is models.Fixation else model.t_ms
    stmt = select(*cols).where(model.session_id.in_(session_ids)).order_by(model.session_id, t, model.seq, model.idx)
    with db.read() as s:
        rows = s.execute(stmt).all()
    df = pd.DataFrame(rows, columns=["session_id", *columns])
    return df


def samples_frame(db: Database, session_ids: list[int]) -> pd.DataFrame:
    """Columns: session_id, t_ms (ms), x, y (normalised, centre 0, +y down), state (ok, blink,
    noFace, uncalibrated), fixation_id, confidence [0,1], distance_cm, head pose (yaw, pitch, roll
    deg; face origin x, y, z cm, camera frame), seq, idx (upload batch and position)."""
    df = _frame(db, models.GazeSample, SAMPLE_COLUMNS, session_ids)
    for c in ("x", "y", "confidence", "distance_cm", "t_ms", *HEAD_COLUMNS):
        df[c] = df[c].astype("float64")
    df["fixation_id"] = df["fixation_id"].astype("Int64")
    return df


def markers_frame(db: Database, session_ids: list[int]) -> pd.DataFrame:
    df = _frame(db, models.Marker, MARKER_COLUMNS, session_ids)
    df["t_ms"] = df["t_ms"].astype("float64")
    df["stimulus_id"] = df["stimulus_id"].astype("Int64")
    return df


def fixations_frame(db: Database, session_ids: list[int]) -> pd.DataFrame:
    """Columns: session_id, fixation_id, onset_ms, duration_ms (ms), x, y (centroid, normalised),
    n_samples, seq, idx."""
    df = _frame(db, models.Fixation, FIXATION_COLUMNS, session_ids)
    for c in ("onset_ms", "duration_ms", "x", "y"):
        df[c] = df[c].astype("float64")
    return df


def valid_mask(samples: pd.DataFrame) -> pd.Series:
    """A sample carries gaze when its state is ``ok`` and x and y are present."""
    return samples["x"].notna() & samples["y"].notna() & (samples["state"] == "ok")


def stimulus_intervals(markers: pd.DataFrame) -> list[tuple[int, float, float]]:
    """(stimulus_id, onset_ms, offset_ms) from stimulus_onset/offset markers; an onset without an
    offset ends at the next onset (or never, +inf)."""
    import pandas as pd

    out: list[tuple[int, float, float]] = []
    open_: tuple[int, float] | None = None
    for m in markers.sort_values("t_ms").itertuples():
        if m.kind == "stimulus_onset" and not pd.isna(m.stimulus_id):
            if open_ is not None:
                out.append((open_[0], open_[1], float(m.t_ms)))
            open_ = (int(m.stimulus_id), float(m.t_ms))
        elif m.kind == "stimulus_offset" and open_ is not None:
            out.append((open_[0], open_[1], float(m.t_ms)))
            open_ = None
    if open_ is not None:
        out.append((open_[0], open_[1], float("inf")))
    return out
