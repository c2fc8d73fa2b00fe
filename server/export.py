"""Exports of stored sessions as tables: CSV and Parquet (with column documentation). The BIDS
eye-tracking export is ``bids.py``."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pandas is imported where used: it costs ~0.5 s of server start-up
    import pandas as pd

import io
import json

import numpy as np

#: The one sample-state vocabulary (schemas.SampleState), as exported.
STATE_LEVELS = {"ok": "gaze valid", "blink": "eyes closed", "noFace": "no measurable face",
                "uncalibrated": "face measured, no personalised gaze yet"}
SAMPLE_COLUMN_DOCS = {
    "session_id": {"Description": "session id on this server"},
    "t_ms": {"Description": "time since the session started (participant clock, performance.now())", "Units": "ms"},
    "x": {"Description": "horizontal point of gaze, normalised: 0 = screen centre, +0.5 = right edge",
          "Units": "normalised screen width"},
    "y": {"Description": "vertical point of gaze, normalised: 0 = screen centre, +0.5 = bottom edge",
          "Units": "normalised screen height"},
    "x_px": {"Description": "horizontal point of gaze from the stimulus area's left edge", "Units": "pixel"},
    "y_px": {"Description": "vertical point of gaze from the stimulus area's top edge", "Units": "pixel"},
    "state": {"Description": "sample state (the tracker's GazeSample.state)", "Levels": STATE_LEVELS},
    "fixation_id": {"Description": "fixation counter from the gaze source; n/a during saccades"},
    "confidence": {"Description": "gaze source confidence", "Units": "arbitrary, 0..1"},
    "distance_cm": {"Description": "eye-to-screen distance estimated by the gaze source", "Units": "cm"},
    "head_yaw_deg": {"Description": "head yaw (R = Ry(yaw) Rx(pitch) Rz(roll), head -> camera)", "Units": "deg"},
    "head_pitch_deg": {"Description": "head pitch", "Units": "deg"},
    "head_roll_deg": {"Description": "head roll", "Units": "deg"},
    "head_x_cm": {"Description": "face origin (midpoint of the eyes), camera frame, +x right", "Units": "cm"},
    "head_y_cm": {"Description": "face origin, camera frame, +y down", "Units": "cm"},
    "head_z_cm": {"Description": "face origin, camera frame, +z forward (away from the camera)", "Units": "cm"},
    "seq": {"Description": "upload batch sequence number"},
    "idx": {"Description": "position within the upload batch"},
}
FIXATION_COLUMN_DOCS = {
    "session_id": {"Description": "session id on this server"},
    "fixation_id": {"Description": "fixation id from the gaze source (the samples' fixation_id)"},
    "onset_ms": {"Description": "fixation start, time since the session started", "Units": "ms"},
    "duration_ms": {"Description": "fixation duration", "Units": "ms"},
    "x": {"Description": "fixation centroid, normalised (0 = screen centre, +0.5 = right edge)"},
    "y": {"Description": "fixation centroid, normalised (0 = screen centre, +0.5 = bottom edge)"},
    "n_samples": {"Description": "samples in the fixation"},
    "seq": {"Description": "upload batch sequence number"},
    "idx": {"Description": "position within the upload batch"},
}
SESSION_COLUMN_DOCS = {
    "session_id": {"Description": "session id on this server"},
    "status": {"Description": "started (not finished), completed or aborted"},
    "started_at": {"Description": "session start, UTC"},
    "finished_at": {"Description": "session end, UTC"},
    "gaze_source": {"Description": "gaze source name and version"},
    "screen_width_px": {"Description": "stimulus area width", "Units": "CSS pixel"},
    "screen_height_px": {"Description": "stimulus area height", "Units": "CSS pixel"},
    "screen_width_cm": {"Description": "stimulus area width measured with a bank card (empty: not measured)", "Units": "cm"},
    "screen_height_cm": {"Description": "stimulus area height measured with a bank card", "Units": "cm"},
    "redirect_url": {"Description": "where the participant was sent at the end (the study's completion or abort URL, "
                                    "filled with the recorded URL parameters)"},
    "<url parameter>": {"Description": "one column per recruitment-panel URL parameter the study records "
                                       "(e.g. PROLIFIC_PID, STUDY_ID, SESSION_ID, workerId, assignmentId, hitId)"},
}
MARKER_COLUMN_DOCS = {
    "session_id": {"Description": "session id on this server"},
    "t_ms": {"Description": "time since the session started", "Units": "ms"},
    "kind": {"Description": "event type (stimulus_onset, stimulus_offset, calibration_*, validation_*, custom)"},
    "stimulus_id": {"Description": "stimulus id for stimulus events"},
    "label": {"Description": "free text sent by the experiment page"},
    "seq": {"Description": "upload batch sequence number"},
    "idx": {"Description": "position within the upload batch"},
}


def redirect_for(status: str, recruitment: dict, url_params: dict) -> str | None:
    """The URL a session with ``status`` sends its participant to (None: none configured, or not finished)."""
    from webeyetrack.server.schemas import fill_redirect

    key = {"completed": "completion_url", "aborted": "abort_url"}.get(status)
    return fill_redirect(recruitment.get(key), url_params) if key else None


def sessions_frame(sessions: list[dict], recruitment: dict) -> pd.DataFrame:
    """One row per session (see SESSION_COLUMN_DOCS); ``sessions`` are dicts with id, status,
    started_at, finished_at, gaze_source, screen and url_params."""
    import pandas as pd

    params = list(dict.fromkeys([*recruitment.get("url_params", []),
                                 *(k for x in sessions for k in (x.get("url_params") or {}))]))
    rows = []
    for x in sessions:
        sc, up = x.get("screen") or {}, x.get("url_params") or {}
        rows.append({"session_id": x["id"], "status": x["status"], "started_at": x.get("started_at"),
                     "finished_at": x.get("finished_at"), "gaze_source": x.get("gaze_source", ""),
                     "screen_width_px": sc.get("width_px"), "screen_height_px": sc.get("height_px"),
                     "screen_width_cm": sc.get("width_cm"), "screen_height_cm": sc.get("height_cm"),
                     **{p: up.get(p) for p in params},
                     "redirect_url": redirect_for(x["status"], recruitment, up)})
    cols = ["session_id", "status", "started_at", "finished_at", "gaze_source", "screen_width_px", "screen_height_px",
            "screen_width_cm", "screen_height_cm", *params, "redirect_url"]
    return pd.DataFrame(rows, columns=cols)


def add_pixels(samples: pd.DataFrame, screens: dict[int, dict]) -> pd.DataFrame:
    """Add x_px, y_px (from the stimulus area's top-left) using each session's screen size."""
    out = samples.copy()
    w = out["session_id"].map(lambda s: screens.get(s, {}).get("width_px", np.nan)).astype(float)
    h = out["session_id"].map(lambda s: screens.get(s, {}).get("height_px", np.nan)).astype(float)
    out.insert(out.columns.get_loc("y") + 1, "x_px", (out["x"] + 0.5) * w)
    out.insert(out.columns.get_loc("x_px") + 1, "y_px", (out["y"] + 0.5) * h)
    return out


#: A text cell starting with one of these is a formula to spreadsheet programs (CSV injection).
FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def spreadsheet_safe(df: pd.DataFrame) -> pd.DataFrame:
    """Text cells that a spreadsheet would evaluate (``=HYPERLINK(...)``, ``+1``, ``@SUM``) get a
    leading ``'``, so they open as the text the participant's page sent. Numbers are untouched."""
    import pandas as pd

    out = df.copy()
    for col in out.columns:
        if out[col].dtype == object or pd.api.types.is_string_dtype(out[col]):
            out[col] = out[col].map(lambda v: "'" + v if isinstance(v, str) and v.startswith(FORMULA_START) else v)
    return out


def to_csv(df: pd.DataFrame) -> bytes:
    """CSV for spreadsheets and scripts; text cells are made :func:`spreadsheet_safe`."""
    return spreadsheet_safe(df).to_csv(index=False).encode("utf-8")


def to_parquet(df: pd.DataFrame, metadata: dict | None = None) -> bytes:
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(df, preserve_index=False)
    if metadata:
        meta = dict(table.schema.metadata or {})
        meta[b"webeyetrack"] = json.dumps(metadata).encode()
        table = table.replace_schema_metadata(meta)
    buf = io.BytesIO()
    pq.write_table(table, buf)
    return buf.getvalue()
