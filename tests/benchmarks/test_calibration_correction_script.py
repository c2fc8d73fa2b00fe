"""benchmarks/calibration_correction.py's session scripts: photo faces alternate the two identities;
--painted gives faces painted from identities that no training set uses, on the same screens and
head paths. No rendering here."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
from webeyetrack.training.synth.identity import parse_identities

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "calibration_correction.py"


@pytest.fixture(scope="module")
def cc():
    spec = importlib.util.spec_from_file_location("calibration_correction_under_test", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_photo_sessions_alternate_the_identities(cc):
    subjects = [cc.session_script(i)[1]["subject"] for i in range(4)]
    assert subjects == ["astronaut-v201", "grace_hopper-v202", "astronaut-v203", "grace_hopper-v204"]


def test_painted_sessions_use_identities_outside_every_training_set(cc):
    for i in range(12):
        photo_label, photo = cc.session_script(i)
        label, painted = cc.session_script(i, painted=True)
        identity, variation = painted["subject"].rsplit("-v", 1)
        assert identity == f"painted{cc.PAINTED_FIRST + i}" and variation == f"{201 + i:03d}"
        assert parse_identities(identity) == (identity,)  # a name the engine renders
        # training sets use painted0-89 (synth_cpu_painted_ft.yaml) and painted1000-1239
        # (synth_cpu_more_painted.yaml); these 12 sessions use painted100-111
        assert int(identity.removeprefix("painted")) >= 90
        # everything but the face is the photo session's
        assert label == photo_label
        assert {k: v for k, v in painted.items() if k != "subject"} == {
            k: v for k, v in photo.items() if k != "subject"
        }


def test_glasses_are_reported_apart(cc):
    # painted101-v202, painted105-v206 and painted111-v212 wear the renderer's glasses
    assert [i for i in range(12) if cc.wears_glasses(cc.session_script(i, painted=True)[1]["subject"])] == [1, 5, 11]
    assert not cc.wears_glasses("grace_hopper-v202")  # her own glasses are part of the photo
    rows = [{"glasses": g, "moved": {"none": v}} for g, v in ((True, 6.0), (False, 2.0), (False, 4.0))]
    assert cc.glasses_split(rows, "none") == (6.0, 3.0, 1)
    with_g, without_g, n = cc.glasses_split([{"glasses": False, "moved": {"none": 1.0}}], "none")
    assert np.isnan(with_g) and without_g == 1.0 and n == 0


def test_pose_shift_compares_the_trackers_head_move_with_the_renders(cc, tmp_path):
    """The head's move between the two validation phases, estimated (face origin, yaw and pitch of
    the model's head input) against the render's truth; frames without a measurement are left out."""
    from types import SimpleNamespace

    from webeyetrack.geometry.head_pose import rotation_from_euler_deg
    from webeyetrack.tracker.gaze_model import pose_vector

    cols = ["frame", "phase", "phase_index", "saccade", "face_origin_x_cm", "face_origin_y_cm", "face_origin_z_cm",
            "head_yaw_deg", "head_pitch_deg"]
    rows, ms = [], []
    for f in range(8):
        moved = f >= 4
        yaw, pitch, z = (8.0, -3.0, 66.0) if moved else (0.0, 0.0, 60.0)
        rows.append([f, "validation", 3 if moved else 1, 0, 1.0 + 4 * moved, 0.5, z, yaw, pitch])
        # the tracker: 1 deg short on yaw and 0.5 cm short in depth once moved; frame 7 has no face
        pose = pose_vector(rotation_from_euler_deg(yaw - moved, pitch, 0.0), (1.0 + 4 * moved, 0.5, z - 0.5 * moved), 50.0)
        ms.append(SimpleNamespace(pose=None if f == 7 else pose))
    (tmp_path / "truth.csv").write_text(",".join(cols) + "\n" + "\n".join(",".join(map(str, r)) for r in rows) + "\n")
    out = cc.pose_shift(tmp_path, ms, [1, 3], 50.0)
    np.testing.assert_allclose(out["true"], [4.0, 0.0, 6.0, 8.0, -3.0], atol=1e-9)
    np.testing.assert_allclose(out["estimated"], [4.0, 0.0, 5.5, 7.0, -3.0], atol=1e-4)  # float32 input
