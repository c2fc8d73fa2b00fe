"""The committed golden vectors still describe the Python geometry (so JS parity means something)."""

import json

import numpy as np
import pytest

from webeyetrack.geometry.camera import Intrinsics
from webeyetrack.geometry.frame import FrameGeometry
from webeyetrack.geometry.golden import DEFAULT_OUT, read_rgb
from webeyetrack.geometry.head_pose import weighted_procrustes
from webeyetrack.geometry.screen import Screen, screen_transform

DOC = json.loads((DEFAULT_OUT / "geometry_vectors.json").read_text())


@pytest.mark.parametrize("case", DOC["cases"], ids=lambda c: c["name"])
def test_golden_case(case, face_model):
    e = case["expected"]
    intr = Intrinsics(**case["intrinsics"])
    img = read_rgb(DEFAULT_OUT / case["image"]["file"], case["image"]["width"], case["image"]["height"])
    f = FrameGeometry(intr, face_model).process(np.array(case["landmarks_px"]), img)
    assert f.status == "ok" and f.eye_state == e["eye_state"]
    np.testing.assert_allclose(f.ear, e["ear"], rtol=1e-9)
    np.testing.assert_allclose(f.recon.R, e["R"], rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(f.recon.face_origin_cm, e["face_origin_cm"], rtol=1e-7)
    np.testing.assert_allclose(f.patch_homography, e["patch_homography"], rtol=1e-7, atol=1e-9)
    want = read_rgb(DEFAULT_OUT / e["patch_file"], 512, 128)
    assert np.abs(f.eye_patch.astype(int) - want).mean() < 0.01


def test_golden_procrustes_and_screen():
    for c in DOC["procrustes_cases"]:
        R, s, t = weighted_procrustes(np.array(c["src"]), np.array(c["dst"]), np.array(c["w"]))
        np.testing.assert_allclose(R, c["R"], atol=1e-10)
        assert s == pytest.approx(c["s"])
    for c in DOC["screen_cases"]:
        s = Screen(**c["screen"])
        np.testing.assert_allclose(s.norm_to_camera(c["norm"]), c["camera"])
        np.testing.assert_allclose(screen_transform(s, Screen(**c["other_screen"])).apply(c["norm"]), c["other_norm"])
