"""`webeyetrack synth frames`, the pose sweep and MediaPipe on a render."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from webeyetrack.training.synth.sweep import render_pose_sweep

from webeyetrack.cli import main

REQUIRED = {"frame", "subject", "iris_px", "head_R", "head_t_cm", "eye_centers_cm", "gaze_dir", "target_cm",
            "target_norm", "focal_px", "mesh_px"}


def test_frames_command_writes_pngs_and_labels(tmp_path):
    out = tmp_path / "frames"
    rc = main(["synth", "frames", "--n", "2", "--seed", "3", "--out", str(out), "--width", "320", "--height", "240"])
    assert rc == 0
    lines = (out / "labels.jsonl").read_text().splitlines()
    assert len(lines) == 2
    for line in lines:
        lab = json.loads(line)
        assert REQUIRED <= set(lab)
        img = cv2.imread(str(out / lab["frame"]))
        assert img.shape == (240, 320, 3)
        assert len(lab["mesh_px"]) == 478 and set(lab["iris_px"]) == {"right", "left"}


def test_frames_command_rejects_bad_counts(tmp_path, capsys):
    assert main(["synth", "frames", "--n", "0", "--out", str(tmp_path)]) == 2
    assert "--n must be positive" in capsys.readouterr().err


def test_pose_sweep_respects_ranges():
    got = list(render_pose_sweep(3, seed=1, yaw_range=(10, 12), pitch_range=(-3, -2), dist_range=(50, 51),
                                 focal_px=300, width=320, height=240))
    assert len(got) == 3
    for img, lab in got:
        assert img.shape == (240, 320, 3)
        yaw, pitch, _ = lab["head_euler_deg"]
        assert 10 - 1e-6 <= yaw <= 12 + 1e-6 and -3 - 1e-6 <= pitch <= -2 + 1e-6
        z = (lab["eye_centers_cm"]["right"][2] + lab["eye_centers_cm"]["left"][2]) / 2
        assert 50 - 1e-6 <= z <= 51 + 1e-6
        assert lab["focal_px"] == 300


def test_mediapipe_finds_the_rendered_face_and_iris():
    pytest.importorskip("mediapipe")
    from webeyetrack.landmarks import FaceLandmarker

    with FaceLandmarker(static_image_mode=True) as fl:
        errs = []
        for img, lab in render_pose_sweep(2, seed=4, dist_range=(45, 50), degradation=0.3):
            det = fl.detect(img)
            assert det.face_present
            for side, c in (("right", 468), ("left", 473)):
                errs.append(np.linalg.norm(det.landmarks_px[c, :2] - lab["iris_px"][side]) / lab["eye_width_px"][side])
    assert np.median(errs) < 0.08
