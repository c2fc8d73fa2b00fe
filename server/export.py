"""Exports of stored sessions: CSV, Parquet, and a BIDS-style eye-tracking layout (zip of TSV files
and JSON sidecars describing columns, units, screen geometry and sampling)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pandas is imported where used: it costs ~0.5 s of server start-up
    import pandas as pd

import io
import json
import re
import zipfile

import numpy as np
from webeyetrack.server.quality import ScreenGeometry, stream_quality

from webeyetrack import __version__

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
MARKER_COLUMN_DOCS = {
    "session_id": {"Description": "session id on this server"},
    "t_ms": {"Description": "time since the session started", "Units": "ms"},
    "kind": {"Description": "event type (stimulus_onset, stimulus_offset, calibration_*, validation_*, custom)"},
    "stimulus_id": {"Description": "stimulus id for stimulus events"},
    "label": {"Description": "free text sent by the experiment page"},
    "seq": {"Description": "upload batch sequence number"},
    "idx": {"Description": "position within the upload batch"},
}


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


def _label(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]", "", text) or "task"


def _tsv(df: pd.DataFrame) -> bytes:
    return spreadsheet_safe(df).to_csv(sep="\t", index=False, na_rep="n/a").encode("utf-8")


def bids_zip(study: dict, sessions: list[dict], samples: pd.DataFrame, markers: pd.DataFrame) -> bytes:
    """A BIDS-style tree: dataset_description.json, and per session
    ``sub-<id>/beh/sub-<id>_task-<study>_eyetrack.tsv`` (+ ``.json`` sidecar) and ``_events.tsv``."""
    import pandas as pd

    task = _label(study["name"])
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("dataset_description.json", json.dumps({
            "Name": study["name"], "BIDSVersion": "1.10.0", "DatasetType": "raw",
            "GeneratedBy": [{"Name": "webeyetrack", "Version": __version__}],
        }, indent=2))
        zf.writestr("participants.tsv", _tsv(pd.DataFrame({
            "participant_id": [f"sub-{s['id']:04d}" for s in sessions],
            "status": [s["status"] for s in sessions],
        })))
        for sess in sessions:
            sub = f"sub-{sess['id']:04d}"
            stem = f"{sub}/beh/{sub}_task-{task}"
            smp = samples[samples["session_id"] == sess["id"]].drop(columns=["session_id"])
            mk = markers[markers["session_id"] == sess["id"]]
            valid = smp["x"].notna() & smp["y"].notna() & (smp["state"] == "ok")
            q = stream_quality(smp["t_ms"].to_numpy(), valid.to_numpy())
            geo = ScreenGeometry.from_session(sess["screen"], study["screen"].get("viewing_distance_cm", 60.0))
            zf.writestr(f"{stem}_eyetrack.tsv", _tsv(smp))
            sidecar = {
                "TaskName": study["name"],
                "Manufacturer": "WebEyeTrack (webcam)",
                "SoftwareVersions": __version__,
                "GazeSource": sess.get("gaze_source", ""),
                "RecordedEye": "cyclopean",
                "SamplingFrequency": None if q.effective_rate_hz is None else round(q.effective_rate_hz, 3),
                "SamplingFrequencyNote": "effective rate (valid samples per second); samples are not evenly spaced",
                "StartTime": 0.0,
                "SampleCoordinateSystem": "gaze-on-screen",
                "SampleCoordinateUnits": "normalised (x, y) and pixel (x_px, y_px)",
                "EnvironmentCoordinates": "x, y: screen centre origin, +x right, +y down; x_px, y_px: top-left origin",
                "ScreenResolution": [sess["screen"].get("width_px"), sess["screen"].get("height_px")],
                "ScreenSize": [round(geo.width_cm / 100, 4), round(geo.height_cm / 100, 4)],
                "ScreenSizeAssumed": geo.assumed,
                "ScreenDistance": round(geo.distance_cm / 100, 4),
                "DataLossPercent": q.data_loss_pct,
                "Columns": list(smp.columns),
                **{c: SAMPLE_COLUMN_DOCS[c] for c in smp.columns if c in SAMPLE_COLUMN_DOCS},
            }
            zf.writestr(f"{stem}_eyetrack.json", json.dumps(sidecar, indent=2))
            ev = pd.DataFrame({
                "onset": mk["t_ms"].to_numpy() / 1000.0,
                "duration": "n/a",
                "trial_type": mk["kind"].to_numpy(),
                "stimulus_id": mk["stimulus_id"].to_numpy(),
                "label": mk["label"].to_numpy(),
            })
            zf.writestr(f"{stem}_events.tsv", _tsv(ev))
            zf.writestr(f"{stem}_events.json", json.dumps({
                "onset": {"Description": "event time since the session started", "Units": "s"},
                "trial_type": MARKER_COLUMN_DOCS["kind"],
                "stimulus_id": MARKER_COLUMN_DOCS["stimulus_id"],
                "label": MARKER_COLUMN_DOCS["label"],
            }, indent=2))
    return buf.getvalue()
