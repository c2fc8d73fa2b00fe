"""Painted identities (training/synth/painted.py): faces no photo is built from, for training variety."""

from __future__ import annotations

import numpy as np
import pytest
from webeyetrack.training.synth.dataset import write_dataset
from webeyetrack.training.synth.identity import IdentityError, load_identity, make_subject, parse_identities
from webeyetrack.training.synth.scene import CameraRanges, FrameSampler

from webeyetrack.geometry.face_model import FaceModel
from webeyetrack.geometry.head_pose import weighted_procrustes
from webeyetrack.landmarks import FaceLandmarker


def test_painted_identities_are_deterministic_distinct_and_in_the_estimators_head_frame():
    a, a2, b = load_identity("painted3"), load_identity.__wrapped__("painted3"), load_identity("painted4")
    assert np.array_equal(a.photo, a2.photo) and np.array_equal(a.vertices, a2.vertices)
    assert np.abs(a.photo.astype(int) - b.photo.astype(int)).mean() > 10  # another face, not another seed of noise
    assert not np.allclose(a.vertices, b.vertices)
    fm = FaceModel.load()
    R, s, t = weighted_procrustes(fm.vertices[fm.procrustes_ids], a.vertices[fm.procrustes_ids], fm.procrustes_weights)
    np.testing.assert_allclose(R, np.eye(3), atol=1e-6)
    np.testing.assert_allclose(t, 0.0, atol=1e-6)
    # the texture coordinates are the head frame's x/y on the canvas
    np.testing.assert_allclose(a.head_to_photo(a.vertices), a.photo_px, atol=1e-9)
    assert a.photo_px.min() > 0 and a.photo_px.max() < a.photo.shape[0]


def test_painted_subjects_render_and_mediapipe_finds_their_face():
    names = tuple(f"painted{k}-v{k % 3:03d}" for k in range(4))
    sampler = FrameSampler(seed=3, subjects=names, cameras=CameraRanges(sizes=((640, 480),)), degradation=0.5)
    found = 0
    with FaceLandmarker(static_image_mode=True, max_num_faces=1) as fl:
        for name in names:
            img, lab, _ = sampler.sample(subject=name, yaw=0.0, pitch=0.0, distance=55.0)
            assert lab["identity"] == name.rsplit("-v", 1)[0]
            res = fl.detect(img)
            if res.face_present:
                found += 1
                # MediaPipe's iris on the rendered eye, near the label's
                for k, side in ((468, "right"), (473, "left")):
                    assert np.linalg.norm(res.landmarks_px[k, :2] - np.asarray(lab["iris_px"][side])) < 6
    assert found >= 3, f"MediaPipe found {found} of 4 painted faces"
    assert make_subject("painted2", 1).variation.skin_tone is not None


def test_identity_lists_and_dataset_option(tmp_path):
    assert parse_identities("astronaut,painted0-2") == ("astronaut", "painted0", "painted1", "painted2")
    for bad in ("nobody", "painted3-1", "astronaut,astronaut", ""):
        with pytest.raises(IdentityError):
            parse_identities(bad)
    man = write_dataset(tmp_path, n=4, seed=1, n_subjects=2, shard_size=4, poses_per_group=2, progress=False,
                        identities=("painted0", "painted1"))
    assert man["generator"]["identities"] == ["painted0", "painted1"]
    assert set(man["subjects"]) <= {"painted0-v000", "painted1-v000"} and man["num_samples"] >= 2
