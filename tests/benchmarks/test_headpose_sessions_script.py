"""benchmarks/headpose_sessions.py on a session written here: ideal landmarks of the canonical face
on a known head path (no rendering, no MediaPipe: the landmark cache is written by the test)."""

from __future__ import annotations

import importlib.util
import json
import time
from pathlib import Path

import numpy as np
import pytest

from webeyetrack.geometry.camera import Intrinsics
from webeyetrack.geometry.face_model import FaceModel
from webeyetrack.geometry.head_pose import rotation_from_euler_deg

ROOT = Path(__file__).resolve().parents[2]


def load(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def hs():
    return load("headpose_sessions_under_test", ROOT / "benchmarks" / "headpose_sessions.py")


def write_session(d: Path, poses) -> None:
    """session.json, truth.csv, an (empty) video older than the landmark cache, and the cache: ideal
    landmarks."""
    synth = load("geometry_conftest", ROOT / "tests" / "geometry" / "conftest.py")._synthetic_landmarks
    fm = FaceModel.load()
    intr = Intrinsics.from_fov(640, 480, 60.0)
    d.mkdir(parents=True)
    (d / "session.json").write_text(json.dumps({"width": 640, "height": 480, "focal_px": intr.fx}))
    (d / "session.webm").write_bytes(b"")
    time.sleep(0.01)
    cols = ["frame", "head_yaw_deg", "head_pitch_deg", "head_roll_deg", "face_origin_x_cm", "face_origin_y_cm", "face_origin_z_cm"]
    rows, lms = [], []
    for i, (yaw, pitch, t) in enumerate(poses):
        R = rotation_from_euler_deg(yaw, pitch, 0.0)
        lm, P = synth(fm, intr, R, np.asarray(t, float), scale=1.0)
        origin = P[[33, 133, 362, 263]].mean(axis=0)
        rows.append([i, yaw, pitch, 0.0, *origin])
        lms.append(lm)
    lms.append(np.full((478, 3), np.nan))  # a frame without a face is skipped
    rows.append([len(poses), 0, 0, 0, 0, 0, 60])
    (d / "truth.csv").write_text(",".join(cols) + "\n" + "\n".join(",".join(map(str, r)) for r in rows) + "\n")
    np.savez_compressed(d / "landmarks.npz", landmarks=np.asarray(lms))


def test_ideal_landmarks_give_the_true_pose_and_the_report_is_written(hs, tmp_path):
    poses = [(0.0, 0.0, (0.0, 4.0, 60.0)), (4.0, -2.0, (1.0, 4.0, 58.0)), (8.0, 3.0, (4.0, 3.0, 54.0)), (-6.0, 5.0, (-3.0, 5.0, 66.0))]
    renders = tmp_path / "renders"
    write_session(renders / "0-painted100-v201", poses)
    write_session(renders / "1-astronaut-v202", poses)
    got = hs.measure_session(renders / "0-painted100-v201", FaceModel.load())
    for e in hs.ESTIMATORS:
        assert len(got[e]["rot"]) == len(poses), e  # the faceless frame left out
        assert max(got[e]["rot"]) < 1.0, e  # the canonical face itself: the pose comes back
    # the distance rests on the 1.2 cm iris the landmarks were drawn with
    assert max(abs(v) for v in got["perspective, tracked"]["dist"]) < 0.02
    out = tmp_path / "out"
    import sys
    argv, sys.argv = sys.argv, ["headpose_sessions.py", "--renders", str(renders), "--sessions", "0-1", "--out", str(out)]
    try:
        assert hs.main() == 0
    finally:
        sys.argv = argv
    doc = json.loads((out / "headpose_sessions.json").read_text())
    assert doc["sessions"] == ["0-painted100-v201", "1-astronaut-v202"]
    assert set(doc["summary"]) == {"painted (1)", "photo (1)", "all (2)"}
    assert doc["summary"]["all (2)"]["perspective, tracked"]["frames"] == 2 * len(poses)
    assert (out / "headpose_sessions.png").stat().st_size > 10_000
