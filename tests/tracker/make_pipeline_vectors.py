"""Shared vectors for the tracker pipeline (Python <-> JS parity).

    .venv/bin/python tests/tracker/make_pipeline_vectors.py

Writes ``tests/tracker/vectors/pipeline.json``: a seeded frame sequence (geometry summaries and raw
points of gaze with fixations, saccades, blinks, lost faces, uncalibrated stretches and a long gap)
and what the Python pipeline (webeyetrack.tracker) makes of it: GazeSamples, fixation events,
calibration stillness/window picks and validation metrics. ``web/test/unit/tracker_parity.test.js``
replays the inputs through the JS pipeline; ``tests/tracker/test_pipeline_parity.py`` checks that
this file still matches the Python code.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

from webeyetrack.geometry.head_pose import euler_angles_deg, rotation_from_euler_deg
from webeyetrack.geometry.screen import Screen
from webeyetrack.tracker.calibration import CalibrationCollector, CalibrationOptions, FrameRecord
from webeyetrack.tracker.fixation import FixationOptions
from webeyetrack.tracker.metrics import validation_metrics
from webeyetrack.tracker.one_euro import OneEuroOptions
from webeyetrack.tracker.pipeline import FrameSummary, GazePipeline

OUT = Path(__file__).resolve().parent / "vectors" / "pipeline.json"
SCREEN = {"width_cm": 34.0, "height_cm": 19.0, "width_px": 1920, "height_px": 1080, "camera_offset_cm": 1.0}
SMOOTHING = {"min_cutoff_hz": 1.0, "beta": 3.0, "d_cutoff_hz": 1.0, "reset_after_ms": 250.0}
FIXATION = {"velocity_threshold_deg_s": 30.0, "min_duration_ms": 60.0, "max_gap_ms": 75.0, "default_distance_cm": 60.0}
CALIBRATION = {"max_head_speed_cm_s": 6.0, "max_head_rot_deg_s": 25.0, "max_samples_per_point": 5}


def make_inputs(seed: int = 11, n: int = 240) -> list[dict]:
    rng = np.random.default_rng(seed)
    frames, t = [], 0.0
    target = np.array([0.0, 0.0])
    head = np.array([0.0, 3.0, 60.0])
    for k in range(n):
        t += 33.333 if k != 150 else 400.0  # one long gap
        if k % 30 == 0:
            target = rng.uniform(-0.4, 0.4, 2)
        head = head + rng.normal(0, [0.05, 0.05, 0.1])
        if k in range(90, 96):
            head = head + np.array([0.6, 0.0, 0.0])  # a fast head movement
        yaw, pitch, roll = rng.normal(0, 0.3, 3) + np.array([5.0, -3.0, 1.0])
        R = rotation_from_euler_deg(yaw, pitch, roll)
        status, eye = "ok", "open"
        if k in (40, 41, 42, 200):
            eye = "closed"
        if k in range(60, 64) or k == 201:
            status = "no_face" if k != 62 else "too_small"
        ear = [0.28 + rng.normal(0, 0.01), 0.3 + rng.normal(0, 0.01)] if status != "no_face" else None
        if eye == "closed":
            ear = [0.12, 0.13]
        raw = (target + rng.normal(0, 0.01, 2)).tolist() if not 20 <= k < 26 else None
        measured = status == "ok"
        frames.append({
            "t": round(t, 3),
            "status": status,
            "eye_state": eye if status != "no_face" else None,
            "ear": ear,
            "R": R.tolist() if measured else None,
            "face_origin_cm": head.tolist() if measured else None,
            "raw_pog": raw,
        })
    return frames


def run_python(frames: list[dict]) -> dict:
    screen = Screen(**SCREEN)
    pipe = GazePipeline(screen, OneEuroOptions(**SMOOTHING), FixationOptions(**FIXATION))
    samples, events = [], []
    coll = CalibrationCollector(CalibrationOptions(**CALIBRATION))
    still = []
    for f in frames:
        summ = FrameSummary(f["status"], f["eye_state"], tuple(f["ear"]) if f["ear"] else None, f["R"],
                            tuple(f["face_origin_cm"]) if f["face_origin_cm"] else None)
        s, ev = pipe.step(f["t"], summ, f["raw_pog"])
        hp = s.head_pose
        samples.append({
            "t": s.t, "x": s.x, "y": s.y, "x_px": s.x_px, "y_px": s.y_px, "state": s.state,
            "fixation_id": s.fixation_id, "confidence": s.confidence, "face_distance_cm": s.face_distance_cm,
            "yaw_deg": hp.yaw_deg if hp else None, "pitch_deg": hp.pitch_deg if hp else None,
        })
        events += [asdict(e) for e in ev]
        r = coll.add_frame(FrameRecord(
            t=f["t"], usable=s.state in ("ok", "uncalibrated"),
            face_origin_cm=tuple(f["face_origin_cm"]) if f["face_origin_cm"] else None,
            angles_deg=tuple(euler_angles_deg(np.array(f["R"]))) if f["R"] else None,
        ))
        still.append(r.still)
    windows = [[frames[0]["t"], frames[100]["t"]], [frames[80]["t"], frames[110]["t"]]]
    picks = [[r.t for r in coll.samples_in(a, b)] for a, b in windows]

    class S:  # samples as attribute objects for validation_metrics
        def __init__(self, d):
            self.state, self.x, self.y, self.face_distance_cm = d["state"], d["x"], d["y"], d["face_distance_cm"]

    val_windows = [(frames[0]["raw_pog"] or [0.0, 0.0], 0, 30), ([0.1, -0.2], 30, 90), ([0.0, 0.0], 140, 240)]
    report = validation_metrics([(tg, [S(d) for d in samples[a:b]]) for tg, a, b in val_windows], screen)
    return {"samples": samples, "events": events, "still": still, "windows": windows, "picks": picks,
            "validation_windows": [[tg, a, b] for tg, a, b in val_windows], "validation": report}


def build() -> dict:
    frames = make_inputs()
    return {
        "about": "generated by tests/tracker/make_pipeline_vectors.py; do not edit",
        "screen": SCREEN, "smoothing": SMOOTHING, "fixation": FIXATION, "calibration": CALIBRATION,
        "frames": frames, "expected": run_python(frames),
    }


if __name__ == "__main__":
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(build()))
    print(OUT)
