"""The BIDS eye-tracking export of a study with several sessions passes the BIDS validator
(PyPI ``bids-validator-deno``, a test extra) with zero errors, and holds what was recorded."""

from __future__ import annotations

import gzip
import io
import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pandas as pd
import pytest

from tests.server.conftest import batch, bearer

VALIDATOR = Path(sys.executable).with_name("bids-validator-deno")


def validator() -> str:
    exe = str(VALIDATOR) if VALIDATOR.exists() else shutil.which("bids-validator-deno")
    if exe is None:
        pytest.fail("bids-validator-deno is not installed: it is a test extra (bash scripts/install.sh --test)")
    return exe


def record_session(env, link_token: str, seed: int, *, states=("ok",) * 30, finish="completed") -> None:
    tok = env.session(link_token, width_cm=34.0, height_cm=19.0)
    h = bearer(tok)
    cal = {"points": [{"target_x": x, "target_y": y, "n_samples": 20} for x, y in ((-0.4, -0.4), (0.4, 0.4), (0, 0))]}
    assert env.client.post("/api/participant/session/calibration", json=cal, headers=h).status_code == 204
    val = {"points": [{"target_x": x, "target_y": y, "samples": [
        {"t_ms": 100.0 * i, "x": x + 0.01 * seed, "y": y, "state": "ok", "distance_cm": 55.0} for i in range(10)]}
        for x, y in ((0.0, 0.0), (0.3, -0.3))]}
    assert env.client.post("/api/participant/session/validation", json=val, headers=h).status_code == 200
    stim = env.stimulus_id
    markers = [{"t_ms": 10.0, "kind": "calibration_start"}, {"t_ms": 200.0, "kind": "calibration_end"},
               {"t_ms": 210.0, "kind": "stimulus_onset", "stimulus_id": stim},
               {"t_ms": 900.0, "kind": "stimulus_offset", "stimulus_id": stim},
               {"t_ms": 950.0, "kind": "custom", "label": "=cmd|' /C calc'!A0"}]
    b = batch(0, n=len(states), t0=0.0, markers=markers)
    for i, (s, st) in enumerate(zip(b["samples"], states, strict=True)):
        s.update(state=st, head_yaw_deg=2.0 * seed, head_pitch_deg=-1.0, head_roll_deg=0.5, head_x_cm=0.0,
                 head_y_cm=3.0, head_z_cm=60.0 + i * 0.1, distance_cm=61.0)
        if st != "ok":
            s.update(x=None, y=None)
        else:
            s["fixation_id"] = 1 + i // 10
    b["fixations"] = [{"fixation_id": k + 1, "onset_ms": k * 333.3, "duration_ms": 300.0, "x": -0.05, "y": 0.05,
                       "n_samples": 10} for k in range(3)]
    assert env.client.post("/api/participant/session/batches", json=b, headers=h).status_code == 201
    assert env.client.post("/api/participant/session/finish", json={"status": finish}, headers=h).status_code == 204


@pytest.fixture
def exported(env, tmp_path):
    study = env.study(name="Free viewing: faces & scenes", description="Look at each picture.")
    r = env.client.post(f"/api/studies/{study['id']}/stimuli", headers=env.auth,
                        json={"name": "a page", "url": "https://example.org/page", "duration_ms": 700})
    env.stimulus_id = r.json()["id"]
    link = env.link(study["id"], max_sessions=10)["token"]
    record_session(env, link, 1)
    record_session(env, link, 2, states=("ok",) * 10 + ("blink",) * 4 + ("noFace",) * 3 + ("ok",) * 13)
    record_session(env, link, 3, states=("uncalibrated",) * 5 + ("ok",) * 25, finish="aborted")
    env.session(link)  # a session that recorded nothing
    r = env.client.get(f"/api/studies/{study['id']}/export/bids", headers=env.auth)
    assert r.status_code == 200 and r.headers["content-type"] == "application/zip"
    root = tmp_path / "bids"
    zipfile.ZipFile(io.BytesIO(r.content)).extractall(root)
    return root


def test_bids_validator_reports_no_errors(exported):
    env = {**os.environ, "NO_COLOR": "1"}
    r = subprocess.run([validator(), str(exported), "--format", "json", "--max-rows", "-1"], capture_output=True,
                       text=True, timeout=300, env=env)
    assert r.stdout.strip(), r.stderr[-2000:]
    report = json.loads(r.stdout)
    issues = report["issues"]["issues"]
    errors = [i for i in issues if i["severity"] == "error"]
    assert errors == [], json.dumps(errors, indent=1)[:4000]
    warnings = sorted({(i["code"], i.get("subCode", "")) for i in issues if i["severity"] == "warning"})
    # what is left are recommendations the server cannot know (license, institution, ontology ids)
    assert {c for c, _ in warnings} <= {"JSON_KEY_RECOMMENDED", "SIDECAR_KEY_RECOMMENDED", "TOO_FEW_AUTHORS"}, warnings
    print("BIDS validator:", report.get("summary", {}).get("schemaVersion"), "0 errors; warnings:", warnings)


def test_bids_files_are_the_eye_tracking_ones(exported):
    subs = sorted(p.name for p in exported.glob("sub-*"))
    assert len(subs) == 3  # the session without samples is left out (and named in the README)
    assert "without gaze samples" in (exported / "README.md").read_text()
    part = pd.read_csv(exported / "participants.tsv", sep="\t")
    assert part["participant_id"].tolist() == subs
    assert part["session_status"].tolist() == ["completed", "completed", "aborted"]
    beh = exported / subs[1] / "beh"
    (physio_json,) = beh.glob("*_recording-eye1_physio.json")
    meta = json.loads(physio_json.read_text())
    assert meta["PhysioType"] == "eyetrack" and meta["RecordedEye"] == "cyclopean"
    assert meta["SampleCoordinateSystem"] == "gaze-on-screen" and meta["Columns"][:3] == [
        "timestamp", "x_coordinate", "y_coordinate"]
    assert meta["SamplingFrequency"] == pytest.approx(30.0, rel=1e-3) and meta["StartTime"] == 0.0
    assert meta["ScreenSize"] == [0.34, 0.19] and meta["ScreenResolution"] == [1600, 900]
    assert meta["CalibrationType"] == "HV3" and meta["CalibrationUnit"] == "pixel" and meta["AverageCalibrationError"] > 0
    data = pd.read_csv(io.BytesIO(gzip.decompress(physio_json.with_suffix(".tsv.gz").read_bytes())), sep="\t",
                       header=None, names=meta["Columns"], na_values="n/a")
    assert len(data) == 30 and data["state"].tolist()[10:17] == ["blink"] * 4 + ["noFace"] * 3
    assert data["x_coordinate"].isna().sum() == 7
    assert data["x_coordinate"].iloc[0] == pytest.approx((-0.1 + 0.5) * 1600)
    assert data["head_yaw"].iloc[0] == 4.0 and data["eye_screen_distance"].iloc[0] == 61.0
    assert physio_json.name == f"{subs[1]}_task-Freeviewingfacesscenes_recording-eye1_physio.json"
    ev_meta = json.loads((beh / physio_json.name.replace("_recording-eye1_physio.json", "_events.json")).read_text())
    sp = ev_meta["StimulusPresentation"]
    assert sp["ScreenOrigin"] == ["top", "left"] and sp["ScreenDistance"] == 0.61
    pev_meta = json.loads(physio_json.with_name(physio_json.name.replace("physio.json", "physioevents.json")).read_text())
    pev = pd.read_csv(io.BytesIO(gzip.decompress(physio_json.with_name(
        physio_json.name.replace("physio.json", "physioevents.tsv.gz")).read_bytes())), sep="\t", header=None,
        names=pev_meta["Columns"], na_values="n/a")
    kinds = pev["trial_type"].value_counts().to_dict()
    assert kinds == {"fixation": 3, "blink": 1, "message": 5}
    blink = pev[pev["trial_type"] == "blink"].iloc[0]
    assert blink["onset"] == pytest.approx(10 * 1000 / 30) and blink["duration"] == pytest.approx(4 / 30)  # ms, s
    assert pev.loc[pev["trial_type"] == "fixation", "duration"].tolist() == [0.3] * 3
    assert pev["onset"].is_monotonic_increasing
    msg = pev.loc[pev["trial_type"] == "message", "message"].tolist()
    assert "calibration_start" in msg and any(m.startswith("stimulus_onset stimulus") for m in msg)
    assert not any(m.startswith("=") for m in msg)  # text cells stay spreadsheet-safe
    events = pd.read_csv(beh / physio_json.name.replace("_recording-eye1_physio.json", "_events.tsv"), sep="\t")
    stim = events[events["trial_type"] == "stimulus"].iloc[0]
    assert stim["onset"] == pytest.approx(0.21) and stim["duration"] == pytest.approx(0.69)
    assert stim["stimulus_name"] == "a page"
