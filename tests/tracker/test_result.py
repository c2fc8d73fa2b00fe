"""The one tracker result (``TrackerResult``): its fields are those of
``tests/tracker/vectors/result_fields.json`` (the JS result is checked against the same file), and its
features on the golden astronaut are the golden geometry values (as in ``web/test/unit/tracker_result.test.js``)."""

from __future__ import annotations

import json
import re
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from webeyetrack.geometry.camera import Intrinsics
from webeyetrack.geometry.frame import FrameGeometry
from webeyetrack.geometry.golden import DEFAULT_OUT, read_rgb
from webeyetrack.landmarks import LandmarkResult
from webeyetrack.tracker import FrameTimings, ResultFeatures, Tracker, TrackerResult
from webeyetrack.tracker.result import face_luma

SPEC = json.loads((Path(__file__).resolve().parent / "vectors" / "result_fields.json").read_text())
GOLDEN = json.loads((DEFAULT_OUT / "geometry_vectors.json").read_text())
CASE = next(c for c in GOLDEN["cases"] if c["name"] == "astronaut")


def snake(name: str) -> str:
    return re.sub(r"(?<=[a-z0-9])([A-Z])", r"_\1", name).lower() if name != "R" else "R"


class GoldenLandmarker:
    """The golden landmarks for every frame (no MediaPipe)."""

    def __init__(self, landmarks_px, num_faces):
        self.lm, self.n = np.array(landmarks_px, np.float64), num_faces

    def detect(self, rgb):
        present = self.lm is not None
        return LandmarkResult(present, self.lm if present else None, self.n if present else 0, (rgb.shape[1], rgb.shape[0]))


@pytest.fixture
def tracker():
    tr = Tracker(model_dir=None, landmarker=GoldenLandmarker(CASE["landmarks_px"], CASE["num_faces"]))
    tr.geometry = FrameGeometry(Intrinsics(**CASE["intrinsics"]), tr.face_model, tr.ear_threshold)
    return tr


def image():
    return read_rgb(DEFAULT_OUT / CASE["image"]["file"], CASE["image"]["width"], CASE["image"]["height"])


def test_fields_are_the_shared_ones():
    assert list(TrackerResult._fields) == [snake(n) for n in SPEC["TrackerResult"]]
    assert [f.name for f in fields(ResultFeatures)] == [snake(n) for n in SPEC["ResultFeatures"]]
    assert [f.name for f in fields(FrameTimings)] == [snake(n) for n in SPEC["FrameTimings"]]


def test_features_only_on_request(tracker):
    r = tracker.process(image(), 0)
    assert isinstance(r, TrackerResult) and r.features is None
    assert r.sample.state == "uncalibrated" and r.events == []
    assert r.timings.geometry > 0
    sample, events = r[:2]
    assert sample is r.sample and events is r.events


def test_features_are_the_golden_values(tracker):
    e = CASE["expected"]
    img = image()
    f = tracker.process(img, 0, features=True).features
    assert f.status == "ok" and f.eye_state == e["eye_state"] and f.num_faces == CASE["num_faces"]
    np.testing.assert_array_equal(f.landmarks_px, np.array(CASE["landmarks_px"]))
    np.testing.assert_allclose(np.array(f.R).reshape(3, 3), e["R"], rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(f.face_origin_cm, e["face_origin_cm"], rtol=1e-7)
    assert f.face_width_cm == pytest.approx(e["face_width_cm"])
    assert f.distance_cm == pytest.approx(float(np.linalg.norm(e["face_origin_cm"])))
    np.testing.assert_allclose(f.eye_features, e["eye_features"], rtol=1e-9)
    want = read_rgb(DEFAULT_OUT / e["patch_file"], 512, 128)
    assert f.eye_patch.shape == (128, 512, 3) and np.abs(f.eye_patch.astype(int) - want).mean() < 0.01
    # the patch's corners, through the patch homography, land on the patch's corners
    H = np.array(e["patch_homography"])
    c = np.c_[np.array(f.eye_patch_corners_px).reshape(4, 2), np.ones(4)] @ H.T
    np.testing.assert_allclose(c[:, :2] / c[:, 2:], [[-0.5, -0.5], [511.5, -0.5], [511.5, 127.5], [-0.5, 127.5]], atol=1e-3)
    assert 20 < f.face_luma < 235


def test_face_luma_is_the_js_formula():
    img = np.zeros((10, 10, 3), np.uint8)
    img[..., 0] = 100
    img[..., 1] = 200
    lm = np.array([[1.2, 2.0, 0], [7.5, 8.9, 0]])
    # box x 1..8, y 2..9, stride 3 -> every sampled pixel is (100, 200, 0)
    assert face_luma(img, lm) == pytest.approx(0.299 * 100 + 0.587 * 200)
    img[2, 1] = 0  # a sampled pixel (x0, y0)
    n = len(range(2, 10, 3)) * len(range(1, 9, 3))
    assert face_luma(img, lm) == pytest.approx((0.299 * 100 + 0.587 * 200) * (n - 1) / n)


def test_no_face_has_no_measurements(tracker):
    tracker._landmarker.lm = None
    f = tracker.process(image(), 0, features=True).features
    assert f.status == "no_face"
    assert all(getattr(f, k) is None for k in ["landmarks_px", "R", "face_origin_cm", "distance_cm", "eye_patch", "eye_patch_corners_px", "eye_features", "face_luma", "ear"])
