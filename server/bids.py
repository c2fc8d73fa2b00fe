"""BIDS export of a study: raw eye-tracking data as the BIDS specification (1.11) defines it, which
the BIDS validator accepts with no error (``tests/server/test_bids.py`` runs it).

Layout (one subject per session, ``sub-<session id>``; the task label is the study name)::

    dataset_description.json  README.md  participants.tsv  participants.json
    sub-0001/beh/sub-0001_task-<T>_events.tsv|.json                     stimuli, calibration, validation, custom
    sub-0001/beh/sub-0001_task-<T>_recording-eye1_physio.tsv.gz|.json   gaze samples (PhysioType eyetrack)
    sub-0001/beh/sub-0001_task-<T>_recording-eye1_physioevents.tsv.gz|.json  fixations, blinks, messages

Clocks and units: zero is the session start (the participant page's clock). ``events.tsv`` onsets
are seconds; the physio ``timestamp`` column and the ``physioevents`` onsets and durations are
milliseconds on the same clock (``StartTime`` = first sample, s); every ``duration`` is in seconds. Gaze ``x_coordinate`` /
``y_coordinate`` are CSS pixels of the stimulus area from its top-left corner
(``SampleCoordinateSystem`` gaze-on-screen; ``StimulusPresentation.ScreenOrigin`` top-left), the
screen size is in m and the eye-screen distance in m, as BIDS wants (``ScreenDistance``: the median
of the tracker's per-sample distance, else the validation's, else the study's assumed distance). Sessions without samples are
listed in the README and left out of the tree (a physio file cannot be empty).
"""

from __future__ import annotations

import gzip
import io
import json
import re
import zipfile
from typing import TYPE_CHECKING

import numpy as np
from webeyetrack.server.data import stimulus_intervals
from webeyetrack.server.export import STATE_LEVELS, spreadsheet_safe
from webeyetrack.server.quality import ScreenGeometry, stream_quality

from webeyetrack import __version__

if TYPE_CHECKING:
    import pandas as pd

BIDS_VERSION = "1.11.1"
#: what the participant page tells the participant (web/public/study/participant.html)
INSTRUCTIONS = ("Sit still with the face visible to the webcam; look at each calibration and validation dot "
                "until it disappears; then look at the stimuli as you like.")
RECORDING = "eye1"

PHYSIO_COLUMNS = {
    "timestamp": {"Description": "time of the sample since the session started (participant page clock)",
                  "Units": "ms"},
    "x_coordinate": {"Description": "horizontal point of gaze from the stimulus area's left edge (n/a unless state is ok)",
                     "Units": "pixel"},
    "y_coordinate": {"Description": "vertical point of gaze from the stimulus area's top edge (n/a unless state is ok)",
                     "Units": "pixel"},
    "state": {"Description": "sample state of the tracker", "Levels": STATE_LEVELS},
    "fixation_id": {"Description": "id of the fixation this sample belongs to (physioevents trial_type fixation)"},
    "confidence": {"Description": "gaze source confidence heuristic, 0 to 1"},
    "eye_screen_distance": {"Description": "eye-to-screen distance estimated by the tracker", "Units": "cm"},
    "head_yaw": {"Description": "head yaw, R = Ry(yaw) Rx(pitch) Rz(roll), head to camera frame", "Units": "deg"},
    "head_pitch": {"Description": "head pitch", "Units": "deg"},
    "head_roll": {"Description": "head roll", "Units": "deg"},
    "head_x": {"Description": "face origin (midpoint of the eyes), camera frame, +x right", "Units": "cm"},
    "head_y": {"Description": "face origin, camera frame, +y down", "Units": "cm"},
    "head_z": {"Description": "face origin, camera frame, +z away from the camera", "Units": "cm"},
}
#: stored sample column -> physio column (after timestamp, x_coordinate, y_coordinate)
_SAMPLE_TO_PHYSIO = {"state": "state", "fixation_id": "fixation_id", "confidence": "confidence",
                     "distance_cm": "eye_screen_distance", "head_yaw_deg": "head_yaw", "head_pitch_deg": "head_pitch",
                     "head_roll_deg": "head_roll", "head_x_cm": "head_x", "head_y_cm": "head_y", "head_z_cm": "head_z"}
PHYSIOEVENTS_COLUMNS = {
    "onset": {"Description": "start of the event on the physio timestamp clock", "Units": "ms"},
    "duration": {"Description": "duration of the event", "Units": "s"},
    "trial_type": {"Description": "kind of event", "Levels": {
        "fixation": "a fixation detected by the tracker (I-VT)", "blink": "a run of samples with state blink",
        "message": "a marker sent by the experiment page (see message)"}},
    "message": {"Description": "marker kind and its stimulus or label (trial_type message)"},
    "x_coordinate": {"Description": "fixation centroid from the stimulus area's left edge", "Units": "pixel"},
    "y_coordinate": {"Description": "fixation centroid from the stimulus area's top edge", "Units": "pixel"},
    "fixation_id": {"Description": "fixation id (the samples' fixation_id)"},
}
EVENTS_COLUMNS = {
    "onset": {"Description": "event start since the session started", "Units": "s"},
    "duration": {"Description": "event duration", "Units": "s"},
    "trial_type": {"Description": "kind of event", "Levels": {
        "stimulus": "a stimulus on screen", "calibration": "calibration targets on screen",
        "validation": "validation targets on screen", "custom": "a marker sent by the experiment page"}},
    "stimulus_id": {"Description": "stimulus id on this server (trial_type stimulus)"},
    "stimulus_name": {"Description": "stimulus name given by the researcher"},
    "label": {"Description": "free text of a custom marker"},
}


def task_label(name: str) -> str:
    """A BIDS label from the study name (letters and digits only)."""
    return re.sub(r"[^A-Za-z0-9]", "", name) or "task"


def _tsv(df: pd.DataFrame, header: bool = True) -> bytes:
    return spreadsheet_safe(df).to_csv(sep="\t", index=False, header=header, na_rep="n/a",
                                       lineterminator="\n").encode("utf-8")


def _gz(data: bytes) -> bytes:
    return gzip.compress(data, mtime=0)


def _json(obj) -> bytes:
    return json.dumps(obj, indent=2, ensure_ascii=False).encode("utf-8")


def _pairs(markers: pd.DataFrame, start: str, end: str) -> list[tuple[float, float]]:
    """(onset_ms, duration_ms) of each start..end marker pair."""
    out, t0 = [], None
    for m in markers.sort_values("t_ms").itertuples():
        if m.kind == start:
            t0 = float(m.t_ms)
        elif m.kind == end and t0 is not None:
            out.append((t0, float(m.t_ms) - t0))
            t0 = None
    return out


def _events(markers: pd.DataFrame, stimuli: dict[int, str]) -> pd.DataFrame:
    import pandas as pd

    rows = []
    for sid, t0, t1 in stimulus_intervals(markers):
        rows.append((t0 / 1000, (t1 - t0) / 1000 if np.isfinite(t1) else None, "stimulus", sid, stimuli.get(sid), None))
    for kind in ("calibration", "validation"):
        for t0, dur in _pairs(markers, f"{kind}_start", f"{kind}_end"):
            rows.append((t0 / 1000, dur / 1000, kind, None, None, None))
    for m in markers[markers["kind"] == "custom"].itertuples():
        rows.append((float(m.t_ms) / 1000, 0.0, "custom", None, None, m.label))
    df = pd.DataFrame(rows, columns=list(EVENTS_COLUMNS))
    df["stimulus_id"] = df["stimulus_id"].astype("Int64")
    return df.sort_values("onset", kind="stable")


def _physio(samples: pd.DataFrame, w_px: float, h_px: float) -> pd.DataFrame:
    import pandas as pd

    out = pd.DataFrame({
        "timestamp": samples["t_ms"].to_numpy(),
        "x_coordinate": ((samples["x"] + 0.5) * w_px).to_numpy(),
        "y_coordinate": ((samples["y"] + 0.5) * h_px).to_numpy(),
    })
    ok = (samples["state"] == "ok").to_numpy()
    out.loc[~ok, ["x_coordinate", "y_coordinate"]] = np.nan
    for src, dst in _SAMPLE_TO_PHYSIO.items():
        out[dst] = samples[src].to_numpy()
    return out


def _blinks(samples: pd.DataFrame) -> list[tuple[float, float]]:
    """(onset_ms, duration_ms) of each run of blink samples; a run lasts until the next sample."""
    t = samples["t_ms"].to_numpy()
    blink = (samples["state"] == "blink").to_numpy()
    out, i = [], 0
    while i < len(t):
        if blink[i]:
            j = i
            while j + 1 < len(t) and blink[j + 1]:
                j += 1
            end = t[j + 1] if j + 1 < len(t) else t[j]
            out.append((float(t[i]), float(end - t[i])))
            i = j + 1
        else:
            i += 1
    return out


def _physioevents(samples, markers, fixations, stimuli, w_px, h_px) -> pd.DataFrame:
    import pandas as pd

    rows = [(f.onset_ms, f.duration_ms / 1000.0, "fixation", None, (f.x + 0.5) * w_px, (f.y + 0.5) * h_px, int(f.fixation_id))
            for f in fixations.itertuples()]
    rows += [(t0, dur / 1000.0, "blink", None, None, None, None) for t0, dur in _blinks(samples)]
    for m in markers.itertuples():
        what = m.kind
        if m.stimulus_id is not None and not (isinstance(m.stimulus_id, float) and np.isnan(m.stimulus_id)) \
                and str(m.stimulus_id) != "<NA>":
            what += f" stimulus {int(m.stimulus_id)} {stimuli.get(int(m.stimulus_id), '')}".rstrip()
        if m.label:
            what += f" {m.label}"
        rows.append((float(m.t_ms), 0.0, "message", what, None, None, None))
    df = pd.DataFrame(rows, columns=list(PHYSIOEVENTS_COLUMNS))
    df["fixation_id"] = df["fixation_id"].astype("Int64")
    return df.sort_values("onset", kind="stable")


def bids_files(study: dict, sessions: list[dict], samples: pd.DataFrame, markers: pd.DataFrame,
               fixations: pd.DataFrame) -> dict[str, bytes]:
    """The dataset as {relative path: bytes}.

    ``study``: name, description, screen (settings), stimuli {id: name}, researcher (name).
    ``sessions``: dicts with id, status, screen, gaze_source, started_at (ISO text), validation
    (a ValidationSummary dict or None), calibration (stored dict or None), n_calibration_points,
    and ``participant`` (extra participants.tsv columns, e.g. recruitment ids; may be empty)."""
    import pandas as pd

    task = task_label(study["name"])
    stimuli = study.get("stimuli", {})
    files: dict[str, bytes] = {}
    files["dataset_description.json"] = _json({
        "Name": study["name"], "BIDSVersion": BIDS_VERSION, "DatasetType": "raw",
        "Authors": [study["researcher"]] if study.get("researcher") else [],
        "GeneratedBy": [{"Name": "webeyetrack", "Version": __version__,
                         "Description": "webcam eye tracking in the browser (WebEyeTrack) and its study server"}],
    })
    included, skipped = [], []
    for sess in sessions:
        (included if (samples["session_id"] == sess["id"]).any() else skipped).append(sess)
    extra_cols = sorted({k for s in included for k in s.get("participant", {})})
    part = pd.DataFrame({
        "participant_id": [f"sub-{s['id']:04d}" for s in included],
        "session_status": [s["status"] for s in included],
        "gaze_source": [s.get("gaze_source") or None for s in included],
        "started_at": [s.get("started_at") for s in included],
        **{c: [s.get("participant", {}).get(c) for s in included] for c in extra_cols},
    })
    files["participants.tsv"] = _tsv(part)
    files["participants.json"] = _json({
        "participant_id": {"Description": "one subject per recorded session: sub-<session id on the server>"},
        "session_status": {"Description": "how the session ended", "Levels": {
            "started": "not finished (still running or abandoned)", "completed": "finished normally",
            "aborted": "ended early by the participant or the page"}},
        "gaze_source": {"Description": "gaze source name and version (pointer-pilot = mouse, not eye data)"},
        "started_at": {"Description": "session start, UTC (ISO 8601)"},
        **{c: {"Description": "where the participant was sent at the end (completion or abort URL)"
               if c == "redirect_url" else f"recruitment-panel URL parameter {c} of the participant's link"}
           for c in extra_cols},
    })
    readme = [f"# {study['name']}", "", study.get("description") or "", "",
              "Webcam eye tracking recorded in participants' browsers with WebEyeTrack "
              f"{__version__}; exported from its study server. One subject per session.",
              "Only numbers were recorded (gaze, head pose, markers), never images or video.", ""]
    rec = study.get("recruitment") or {}
    if rec.get("url_params"):
        readme += ["Recruitment: URL parameters recorded per session (participants.tsv): "
                   + ", ".join(rec["url_params"]) + ".",
                   f"Completion URL: {rec.get('completion_url') or 'none'}; abort URL: {rec.get('abort_url') or 'none'}.", ""]
    if skipped:
        readme += ["Sessions without gaze samples (not in this dataset): "
                   + ", ".join(f"{s['id']} ({s['status']})" for s in skipped), ""]
    files["README.md"] = "\n".join(readme).encode("utf-8")

    default_d = study.get("screen", {}).get("viewing_distance_cm", 60.0)
    for sess in included:
        sub = f"sub-{sess['id']:04d}"
        stem = f"{sub}/beh/{sub}_task-{task}"
        smp = samples[samples["session_id"] == sess["id"]].sort_values(["t_ms", "seq", "idx"], kind="stable")
        mk = markers[markers["session_id"] == sess["id"]]
        fx = fixations[fixations["session_id"] == sess["id"]]
        val = sess.get("validation") or {}
        d = smp["distance_cm"].dropna()  # the tracker's eye-screen distance, else the validation's, else the study's
        measured = float(d.median()) if len(d) else (val.get("viewing_distance_cm") if val else None)
        geo = ScreenGeometry.from_session(sess["screen"], default_d, measured)
        w_px = float(sess["screen"].get("width_px", 1920))
        h_px = float(sess["screen"].get("height_px", 1080))
        valid = (smp["state"] == "ok") & smp["x"].notna() & smp["y"].notna()
        q = stream_quality(smp["t_ms"].to_numpy(), valid.to_numpy())
        nominal = 1000.0 / q.median_interval_ms if q.median_interval_ms else None

        files[f"{stem}_events.tsv"] = _tsv(_events(mk, stimuli))
        task_meta = {"TaskName": study["name"], **({"TaskDescription": study["description"]}
                                                   if study.get("description") else {}),
                     "Instructions": INSTRUCTIONS}
        files[f"{stem}_events.json"] = _json({
            **task_meta,
            **{k: v for k, v in EVENTS_COLUMNS.items() if k not in ("onset", "duration")},
            "StimulusPresentation": {
                "SoftwareName": "WebEyeTrack study page (web browser)",
                "SoftwareVersion": __version__,
                "ScreenOrigin": ["top", "left"],
                "ScreenResolution": [int(w_px), int(h_px)],
                "ScreenSize": [round(geo.width_cm / 100, 5), round(geo.height_cm / 100, 5)],
                "ScreenDistance": round(geo.distance_cm / 100, 4),
                "HeadStabilization": "none",
            },
        })
        physio = _physio(smp, w_px, h_px)
        files[f"{stem}_recording-{RECORDING}_physio.tsv.gz"] = _gz(_tsv(physio, header=False))
        sidecar = {
            **task_meta,
            "PhysioType": "eyetrack",
            "SamplingFrequency": round(nominal, 3) if nominal else 30.0,
            "SamplingFrequencyEffective": round(q.effective_rate_hz, 3) if q.effective_rate_hz else None,
            "StartTime": float(smp["t_ms"].iloc[0]) / 1000.0,
            "Columns": list(physio.columns),
            "RecordedEye": "cyclopean",
            "SampleCoordinateSystem": "gaze-on-screen",
            "SampleCoordinateUnits": "pixel",
            "EnvironmentCoordinates": ["top", "left"],
            "ScreenSize": [round(geo.width_cm / 100, 5), round(geo.height_cm / 100, 5)],
            "ScreenSizeAssumed": geo.assumed,
            "ScreenResolution": [int(w_px), int(h_px)],
            "ScreenDistance": round(geo.distance_cm / 100, 4),
            "Manufacturer": "WebEyeTrack (webcam)",
            "ManufacturersModelName": (sess.get("gaze_source") or "unknown")[:100],
            "SoftwareVersions": __version__,
            "EyeTrackingMethod": "webcam, appearance-based (BlazeGaze) with metric head pose",
            "RecordingNote": "samples are not evenly spaced: SamplingFrequency is 1000 / median interval; "
                             "the timestamp column gives each sample's time",
            "DataLossPercent": q.data_loss_pct,
            **{c: PHYSIO_COLUMNS[c] for c in physio.columns},
        }
        cal = sess.get("calibration") or {}
        if cal.get("points"):
            sidecar["CalibrationCount"] = 1
            sidecar["CalibrationType"] = f"HV{len(cal['points'])}"  # horizontal and vertical, n targets
            sidecar["CalibrationUnit"] = "pixel"
            sidecar["CalibrationPosition"] = [[(p["target_x"] + 0.5) * w_px, (p["target_y"] + 0.5) * h_px]
                                              for p in cal["points"]]
        if val.get("accuracy_deg") is not None:  # validation accuracy (deg), the tracker's metric
            sidecar["AverageCalibrationError"] = round(val["accuracy_deg"], 4)
            per = [p["accuracy_deg"] for p in val.get("points", []) if p.get("accuracy_deg") is not None]
            if per:
                sidecar["MaximalCalibrationError"] = round(max(per), 4)
        files[f"{stem}_recording-{RECORDING}_physio.json"] = _json(
            {k: v for k, v in sidecar.items() if v is not None})
        pev = _physioevents(smp, mk, fx, stimuli, w_px, h_px)
        files[f"{stem}_recording-{RECORDING}_physioevents.tsv.gz"] = _gz(_tsv(pev, header=False))
        files[f"{stem}_recording-{RECORDING}_physioevents.json"] = _json({
            "TaskName": study["name"],
            "Columns": list(pev.columns), "OnsetSource": "timestamp",
            "Description": "fixations and blinks from the tracker, and the experiment page's markers",
            **PHYSIOEVENTS_COLUMNS,
        })
    return files


def bids_zip(study: dict, sessions: list[dict], samples: pd.DataFrame, markers: pd.DataFrame,
             fixations: pd.DataFrame) -> bytes:
    """:func:`bids_files` as one zip (the dataset's root at the zip's root)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for path, data in bids_files(study, sessions, samples, markers, fixations).items():
            zf.writestr(path, data)
    return buf.getvalue()
