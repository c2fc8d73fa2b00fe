import numpy as np
import pytest

from webeyetrack import constants
from webeyetrack.geometry.camera import Intrinsics
from webeyetrack.geometry.frame import FrameGeometry
from webeyetrack.geometry.head_pose import (
    FaceScaleEstimator,
    MeasurementError,
    euler_angles_deg,
    iris_diameter,
    reconstruct_face,
    refine_depth,
    rotation_from_euler_deg,
    rotation_weights,
    unit_depth_cloud,
    weighted_procrustes,
)


def rot_err_deg(A, B):
    d = A @ B.T
    return float(np.degrees(np.arccos(np.clip((np.trace(d) - 1) / 2, -1, 1))))


def test_weighted_procrustes_recovers_similarity():
    rng = np.random.default_rng(1)
    src = rng.normal(size=(40, 3))
    R = rotation_from_euler_deg(30, -20, 10)
    dst = 1.7 * src @ R.T + np.array([1.0, -2.0, 50.0])
    R2, s, t = weighted_procrustes(src, dst, rng.uniform(0.1, 1, 40))
    assert rot_err_deg(R2, R) < 1e-6
    assert s == pytest.approx(1.7, rel=1e-9)
    np.testing.assert_allclose(t, [1.0, -2.0, 50.0], atol=1e-9)
    assert np.linalg.det(R2) == pytest.approx(1.0)


def test_procrustes_never_returns_a_reflection():
    rng = np.random.default_rng(2)
    src = rng.normal(size=(20, 3))
    dst = src * np.array([-1.0, 1.0, 1.0])  # mirror image: best proper rotation, not a reflection
    R, _, _ = weighted_procrustes(src, dst, np.ones(20))
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_euler_roundtrip():
    for ang in [(10, -5, 3), (-25, 15, -10), (0, 0, 0)]:
        np.testing.assert_allclose(euler_angles_deg(rotation_from_euler_deg(*ang)), ang, atol=1e-9)


@pytest.mark.parametrize("seed", range(5))
def test_reconstruction_is_exact_on_ideal_landmarks(face_model, seed, synth_lm):
    rng = np.random.default_rng(seed)
    intr = Intrinsics.from_focal(640, 480, rng.uniform(450, 900))
    R = rotation_from_euler_deg(rng.uniform(-25, 25), rng.uniform(-15, 15), rng.uniform(-10, 10))
    t = np.array([rng.uniform(-8, 8), rng.uniform(-4, 6), rng.uniform(45, 75)])
    lm, P = synth_lm(face_model, intr, R, t)
    rec = reconstruct_face(lm, intr, face_model)
    assert rot_err_deg(rec.R, R) < 0.02  # orthogonal iteration: fixed step count
    true_origin = (P[33] + P[133] + P[362] + P[263]) / 4
    assert abs(rec.face_origin_cm[2] - true_origin[2]) / true_origin[2] < 2e-3
    np.testing.assert_allclose(rec.face_origin_cm, true_origin, atol=0.2)
    assert rec.scale == pytest.approx(0.92, rel=2e-3)
    assert 1 <= rec.depth_iterations <= constants.DEPTH_MAX_ITERATIONS


def test_depth_refinement_respects_step_cap_and_iteration_cap(face_model, synth_lm):
    intr = Intrinsics.from_focal(640, 480, 600)
    lm, _ = synth_lm(face_model, intr, np.eye(3), np.array([0, 0, 200.0]))
    unit = unit_depth_cloud(lm, intr)
    shape = (unit - unit[4]) * 200.0
    z, iters = refine_depth(shape, lm, unit[4], intr)
    assert iters == constants.DEPTH_MAX_ITERATIONS
    assert z == pytest.approx(constants.DEPTH_INIT_CM + 10 * constants.DEPTH_STEP_CAP_CM)


def test_known_face_width_sets_the_depth(face_model, synth_lm):
    intr = Intrinsics.from_focal(640, 480, 600)
    lm, P = synth_lm(face_model, intr, np.eye(3), np.array([0, 0, 60.0]), iris_cm=1.0)
    wrong = reconstruct_face(lm, intr, face_model)  # iris assumed 1.2 cm: face looks 20 % bigger
    true_width = np.linalg.norm(P[356] - P[127])
    right = reconstruct_face(lm, intr, face_model, face_width_cm=true_width)
    z_true = (P[33, 2] + P[263, 2]) / 2
    assert wrong.face_origin_cm[2] > 1.15 * z_true
    assert abs(right.face_origin_cm[2] - z_true) / z_true < 5e-3


def test_too_small_face_is_an_error_not_a_pose(face_model, synth_lm):
    intr = Intrinsics.from_focal(640, 480, 100)
    lm, _ = synth_lm(face_model, intr, np.eye(3), np.array([0, 0, 60.0]))
    with pytest.raises(MeasurementError, match="too small"):
        reconstruct_face(lm, intr, face_model)


def test_face_scale_estimator_is_robust_and_keeps_adapting():
    est = FaceScaleEstimator(window=9)
    assert est.value() is None
    for w in [14.0, 14.2, 13.9, 30.0, 14.1]:  # 30 cm is implausible and rejected
        est.offer(w, np.eye(3))
    assert est.value() == pytest.approx(14.05)
    assert not est.offer(14.0, rotation_from_euler_deg(40, 0, 0))  # turned head ignored
    assert not est.offer(14.0, np.eye(3), eyes_open=False)
    for _ in range(9):
        est.offer(15.0, np.eye(3))  # a new person: the window moves on
    assert est.value() == pytest.approx(15.0)


# --- the selectable head-pose methods (constants.HEAD_POSE_METHODS) ------------------------------


@pytest.mark.parametrize("method", constants.HEAD_POSE_METHODS)
def test_both_methods_are_exact_on_ideal_landmarks(face_model, synth_lm, method):
    intr = Intrinsics.from_focal(640, 480, 700)
    R = rotation_from_euler_deg(18, -9, 4)
    t = np.array([3.0, 2.0, 58.0])
    lm, P = synth_lm(face_model, intr, R, t)
    rec = reconstruct_face(lm, intr, face_model, method=method)
    assert rot_err_deg(rec.R, R) < 0.02
    true_origin = (P[33] + P[133] + P[362] + P[263]) / 4
    assert abs(rec.face_origin_cm[2] - true_origin[2]) / true_origin[2] < 2e-3


def test_perspective_iris_ignores_the_lid_cut_vertical_diameter(face_model, synth_lm):
    """Lids that hide the top and bottom of the iris shorten its vertical ring diameter: the
    paper's mean of both diameters then makes the face look farther, the horizontal one does not."""
    intr = Intrinsics.from_focal(640, 480, 600)
    lm, P = synth_lm(face_model, intr, rotation_from_euler_deg(5, 3, 0), np.array([0.0, 1.0, 60.0]))
    cut = lm.copy()
    for centre, ring in ((468, (469, 470, 471, 472)), (473, (474, 475, 476, 477))):
        for k in (ring[1], ring[3]):  # the vertical pair, 30 % towards the centre
            cut[k, :2] = lm[centre, :2] + 0.7 * (lm[k, :2] - lm[centre, :2])
    z_true = ((P[33] + P[133] + P[362] + P[263]) / 4)[2]
    paper = reconstruct_face(cut, intr, face_model, method="paper")
    persp = reconstruct_face(cut, intr, face_model, method="perspective")
    assert paper.face_origin_cm[2] > 1.1 * z_true
    assert abs(persp.face_origin_cm[2] - z_true) / z_true < 3e-3
    assert iris_diameter(cut[:, :2], "perspective") == pytest.approx(iris_diameter(lm[:, :2], "perspective"))
    assert iris_diameter(cut[:, :2], "paper") < 0.9 * iris_diameter(lm[:, :2], "paper")


def test_perspective_refinement_weights_are_equal_and_paper_keeps_mediapipe_s(face_model):
    w = rotation_weights(face_model, "perspective")
    assert len(w) == len(face_model.procrustes_ids) and np.ptp(w) == 0.0
    np.testing.assert_array_equal(rotation_weights(face_model, "paper"), face_model.procrustes_weights)


def test_default_method_is_the_shipped_one_and_unknown_methods_fail(face_model, synth_lm):
    assert constants.HEAD_POSE_METHOD == "paper"  # BlazeGaze was trained on it (constants.py)
    intr = Intrinsics.from_focal(640, 480, 600)
    lm, _ = synth_lm(face_model, intr, np.eye(3), np.array([0.0, 0.0, 60.0]))
    with pytest.raises(ValueError, match="head-pose method"):
        reconstruct_face(lm, intr, face_model, method="pnp")
    with pytest.raises(ValueError, match="head-pose method"):
        FrameGeometry(intr, face_model, head_pose_method="pnp")


def test_frame_geometry_passes_its_method_on(face_model, synth_lm):
    intr = Intrinsics.from_focal(640, 480, 600)
    lm, _ = synth_lm(face_model, intr, rotation_from_euler_deg(12, -6, 2), np.array([1.0, 0.0, 55.0]))
    cut = lm.copy()
    cut[[470, 472, 475, 477], 1] = 0.5 * (cut[[470, 472, 475, 477], 1] + cut[[468, 468, 473, 473], 1])
    for method in constants.HEAD_POSE_METHODS:
        got = FrameGeometry(intr, face_model, head_pose_method=method).process(cut).recon
        alone = reconstruct_face(cut, intr, face_model, method=method)
        np.testing.assert_allclose(got.face_origin_cm, alone.face_origin_cm, rtol=1e-12)
        np.testing.assert_allclose(got.R, alone.R, atol=1e-12)
