"""Real-dataset loaders on tiny fixtures written in each dataset's published layout, and the
conversion of their frames into contract-(2) shards through the inference preprocessing."""

from __future__ import annotations

import csv
import json

import cv2
import numpy as np
import pytest
import scipy.io
from webeyetrack.training.blazegaze.data import ShardDataset
from webeyetrack.training.datasets import eye_of_the_typer, eyediap, gazecapture, mpiifacegaze
from webeyetrack.training.datasets.common import RawSample, convert_to_shards


def _face_jpg(path):
    import skimage.data

    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), cv2.cvtColor(skimage.data.astronaut(), cv2.COLOR_RGB2BGR))


def _mpii(root, blank=False):
    d = root / "p01"
    (d / "Calibration").mkdir(parents=True)
    scipy.io.savemat(d / "Calibration" / "Camera.mat", {"cameraMatrix": np.array([[900.0, 0, 256], [0, 900, 256], [0, 0, 1]]),
                                                        "distCoeffs": np.zeros((1, 5))})
    scipy.io.savemat(d / "Calibration" / "screenSize.mat", {"height_pixel": 900.0, "width_pixel": 1440.0,
                                                            "height_mm": 207.0, "width_mm": 331.0})
    scipy.io.savemat(d / "Calibration" / "monitorPose.mat", {"rvects": np.zeros((3, 1)), "tvecs": np.zeros((3, 1))})
    lines = []
    for i, (day, x, y) in enumerate([("day01", 720, 450), ("day01", 0, 0), ("day02", 1440, 900)]):
        rel = f"{day}/{i:04d}.jpg"
        if blank:
            (d / day).mkdir(exist_ok=True)
            cv2.imwrite(str(d / rel), np.zeros((64, 64, 3), np.uint8))
        else:
            _face_jpg(d / rel)
        vals = [rel, x, y] + [100] * 12 + [0.1, 0.2, 0.3, 10, 20, 600] + [0, 0, 600] + [-150, 10, -5] + ["left"]
        lines.append(" ".join(str(v) for v in vals))
    (d / "p01.txt").write_text("\n".join(lines) + "\n")
    return root


def test_mpiifacegaze_layout_and_conversion_to_shards(tmp_path):
    samples = list(mpiifacegaze.load(_mpii(tmp_path / "MPIIFaceGaze")))
    assert len(samples) == 3
    s0, s1, s2 = samples
    np.testing.assert_allclose(s0.target_norm, [0, 0])
    np.testing.assert_allclose(s1.target_norm, [-0.5, -0.5])
    np.testing.assert_allclose(s2.target_cm, [33.1, 20.7])
    np.testing.assert_allclose(s0.target_camera_cm, [-15, 1, -0.5])
    assert s0.camera == (900.0, 900.0, 256.0, 256.0)
    assert [s.pose_group for s in samples] == [0, 0, 1]  # one group per recording day
    # conversion: real MediaPipe + FrameGeometry on a real face photo
    out = tmp_path / "shards"
    res = convert_to_shards(samples, out)
    assert res["written"] == 3
    ds = ShardDataset([out])
    assert ds.subjects == ["mpiifacegaze-p01"]
    p = ds.patches(np.arange(3))
    assert p.shape == (3, 128, 512, 3) and p.std() > 5
    assert np.all(ds.frames["face_origin_cm"][:, 2] > 0)
    assert ds.frames["eye_features"].shape[1] == 6
    assert np.all(ds.frames["true_eye_to_target_cm"] > 0)


def test_conversion_drops_faceless_frames(tmp_path):
    samples = list(mpiifacegaze.load(_mpii(tmp_path / "M", blank=True)))
    with pytest.raises(ValueError, match="no usable frame.*'no_face': 3"):
        convert_to_shards(samples, tmp_path / "out")


def test_mpiifacegaze_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no p00..p14"):
        list(mpiifacegaze.load(tmp_path))
    root = _mpii(tmp_path / "M", blank=True)
    (root / "p01" / "p01.txt").write_text("day01/0000.jpg 1 2 3\n")
    with pytest.raises(ValueError, match="expected 28 fields"):
        list(mpiifacegaze.load(root))


def _gazecapture(root):
    rec = root / "00002"
    (rec / "frames").mkdir(parents=True)
    n = 4
    names = [f"{i:05d}.jpg" for i in range(n)]
    for nm in names:
        cv2.imwrite(str(rec / "frames" / nm), np.zeros((8, 8, 3), np.uint8))
    xp, yp = [10.0, 310.0, 160.0, 10.0], [20.0, 20.0, 300.0, 548.0]
    cm = 0.0155  # cm per point
    dots = {"DotNum": list(range(n)), "XPts": xp, "YPts": yp, "Time": [0.1 * i for i in range(n)],
            "XCam": [(x - 160) * cm for x in xp], "YCam": [-(y + 50) * cm for y in yp]}
    for name, obj in {
        "frames.json": names, "dotInfo.json": dots,
        "screen.json": {"H": [568.0] * n, "W": [320.0] * n, "Orientation": [1, 1, 1, 3]},
        "appleFace.json": {"IsValid": [1, 1, 0, 1]}, "appleLeftEye.json": {"IsValid": [1] * n},
        "appleRightEye.json": {"IsValid": [1] * n}, "info.json": {"TotalFrames": n, "Dataset": "train"},
    }.items():
        (rec / name).write_text(json.dumps(obj))
    return root


def test_gazecapture_layout(tmp_path):
    root = _gazecapture(tmp_path / "GC")
    s = list(gazecapture.load(root))
    assert [x.frame_id for x in s] == [0, 1, 3]  # frame 2 has no iOS face detection
    np.testing.assert_allclose(s[0].target_norm, [10 / 320 - 0.5, 20 / 568 - 0.5])
    np.testing.assert_allclose(s[0].screen_cm, [320 * 0.0155, 568 * 0.0155], rtol=1e-6)
    np.testing.assert_allclose(s[1].target_camera_cm, [-(150 * 0.0155), 70 * 0.0155, 0], rtol=1e-6)
    assert [x.pose_group for x in s] == [1, 1, 3]
    assert list(gazecapture.load(root, split="test")) == []
    assert isinstance(s[0].image_path, type(root)) and s[0].image_path.exists()


def _eyediap(root):
    sess = root / "Data" / "3_A_CS_M"
    sess.mkdir(parents=True)
    (sess / "rgb_vga_calibration.txt").write_text(
        "[resolution]\n640 480\n[intrinsics]\n600 0 320\n0 610 240\n0 0 1\n[R]\n1 0 0\n0 1 0\n0 0 1\n[T]\n0 0 0\n")
    (sess / "screen_coordinates.txt").write_text(
        "frame;x;y;X;Y;Z\n0;960;540;0.1;0.2;0.0\n1;0;0;0;0;0\n2;1920;0;-0.2;0.05;0.01\n")
    (root / "Data" / "3_A_FT_S").mkdir()
    return root


def test_eyediap_layout(tmp_path):
    s = list(eyediap.load(_eyediap(tmp_path / "E")))
    assert [x.frame_id for x in s] == [0, 2]  # (0,0) rows are missing targets; FT sessions skipped
    np.testing.assert_allclose(s[0].target_norm, [0, 0])
    np.testing.assert_allclose(s[1].target_norm, [0.5, -0.5])
    np.testing.assert_allclose(s[0].target_camera_cm, [10, 20, 0])
    assert s[0].camera == (600.0, 610.0, 320.0, 240.0) and s[0].pose_group == 1
    assert s[0].video_path.name == "rgb_vga.mov" and s[0].video_frame == 0
    with pytest.raises(ValueError, match="session name"):
        list(eyediap.load_session(tmp_path / "badname"))


def test_eye_of_the_typer_layout(tmp_path):
    p = tmp_path / "EOT" / "P_07"
    for vid, rows in {"1491_2_-study-dot_test_instructions": [], "1491_3_-study-dot_test": [
        ("f1.png", 0.5, 0.5, 0.5, 0.5), ("f2.png", 0.2, 0.3, 0.4, 0.5), ("f3.png", -1, 0.3, 0.4, 0.5)],
            "1491_4_-study-typing": [("t.png", 0.5, 0.5, 0.5, 0.5)]}.items():
        (p / vid).mkdir(parents=True)
        with open(p / vid / "gazePredictions.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["frameImageFile", "frameTimeStamp", "tobiiLeftEyeGazeX", "tobiiLeftEyeGazeY",
                        "tobiiRightEyeGazeX", "tobiiRightEyeGazeY", "webgazerX", "webgazerY"])
            for r in rows:
                w.writerow([f"./{r[0]}", 100, *r[1:], 0, 0])
    (p / "specs.json").write_text(json.dumps({"screen_cm": [30.0, 20.0]}))
    s = list(eye_of_the_typer.load(tmp_path / "EOT"))
    assert len(s) == 2  # typing video ignored, lost-eye row skipped
    np.testing.assert_allclose(s[1].target_norm, [-0.2, -0.1])
    np.testing.assert_allclose(s[1].target_cm, [9.0, 8.0])
    assert s[0].image_path == p / "1491_3_-study-dot_test" / "f1.png"
    assert {x.pose_group for x in s} == {1}
    assert isinstance(s[0], RawSample)


def test_convert_dataset_cli(tmp_path, capsys):
    from webeyetrack.cli import main

    root = _mpii(tmp_path / "MPII")
    assert main(["convert-dataset", "mpiifacegaze", str(root), "--out", str(tmp_path / "s"), "--limit", "2"]) == 0
    assert "wrote 2 frames" in capsys.readouterr().out
    assert main(["convert-dataset", "gazecapture", str(tmp_path / "nothing"), "--out", str(tmp_path / "t")]) == 2
