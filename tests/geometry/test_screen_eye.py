import numpy as np
import pytest

from webeyetrack.geometry.camera import Intrinsics
from webeyetrack.geometry.eye_patch import eye_patch_homography, warp_eye_patch
from webeyetrack.geometry.eye_state import eye_aspect_ratio, eye_state
from webeyetrack.geometry.frame import FrameGeometry
from webeyetrack.geometry.head_pose import reconstruct_face, rotation_from_euler_deg
from webeyetrack.geometry.screen import Screen, angular_error_deg, screen_transform


def test_screen_conventions():
    s = Screen(34, 19, 1920, 1080, 1.0)
    np.testing.assert_allclose(s.norm_to_cm([0, 0]), [17, 9.5])
    np.testing.assert_allclose(s.norm_to_px([0.5, -0.5]), [1920, 0])
    np.testing.assert_allclose(s.px_to_norm(s.norm_to_px([0.2, 0.3])), [0.2, 0.3])
    # top-left as the user sees it is on the camera's +x side, just below the camera
    np.testing.assert_allclose(s.norm_to_camera([-0.5, -0.5]), [17, 1.0, 0])
    np.testing.assert_allclose(s.camera_to_norm(s.norm_to_camera([0.1, -0.2])), [0.1, -0.2])
    eye = np.array([2.0, -3.0, 60.0])
    target = s.norm_to_camera([0.3, 0.1])
    np.testing.assert_allclose(s.ray_to_norm(eye, target - eye), [0.3, 0.1], atol=1e-12)
    with pytest.raises(ValueError):
        s.ray_to_norm(eye, np.array([0, 0, 1.0]))
    assert angular_error_deg(1.0, 57.29) == pytest.approx(1.0, rel=1e-3)


def test_screen_transform_is_the_same_physical_point():
    # BlazeGaze answers on its training screen; the tracker re-expresses that on the user's screen
    model, user = Screen(34, 19, 1920, 1080, 1.0), Screen(52.7, 29.6, 2560, 1440, 2.5)
    tr = screen_transform(model, user)
    pts = np.array([[0.0, 0.0], [-0.5, -0.5], [0.31, 0.12], [0.5, 0.5]])
    np.testing.assert_allclose(tr.apply(pts), user.camera_to_norm(model.norm_to_camera(pts)), atol=1e-12)
    np.testing.assert_allclose(tr.invert(tr.apply(pts)), pts, atol=1e-12)
    # a ray meets both screens at the same camera-plane point
    eye, d = np.array([1.0, 8.0, 60.0]), np.array([0.05, -0.1, -1.0])
    np.testing.assert_allclose(tr.apply(model.ray_to_norm(eye, d)), user.ray_to_norm(eye, d), atol=1e-12)
    assert screen_transform(model, model).identity
    # a bigger screen: the model's edge is inside the user's screen
    assert abs(tr.apply([0.5, 0.0])[0]) < 0.5


def test_intrinsics_from_fov():
    i = Intrinsics.from_fov(640, 480, 60)
    assert i.fx == pytest.approx(320 / np.tan(np.radians(30)))
    assert (i.cx, i.cy) == (319.5, 239.5)
    with pytest.raises(ValueError):
        Intrinsics.from_fov(640, 480, 0)


def test_ear_open_and_closed(face_model, synth_lm):
    intr = Intrinsics.from_focal(640, 480, 600)
    lm, _ = synth_lm(face_model, intr, np.eye(3), np.array([0, 0, 60.0]))
    ears = eye_aspect_ratio(lm)
    closed = lm.copy()
    for up, down in ((160, 144), (158, 153), (385, 380), (387, 373)):
        mid = (lm[up] + lm[down]) / 2
        closed[up], closed[down] = mid, mid
    assert min(ears) > 0.0 and eye_state(ears, threshold=min(ears) * 0.5) == "open"
    assert eye_state(eye_aspect_ratio(closed)) == "closed"


def test_eye_patch_is_upright_and_centred(face_model, synth_lm):
    """Draw two dots at the eye centres in a rolled, off-centre face: in the patch they land on
    one horizontal line, symmetric about the patch centre."""
    import cv2

    intr = Intrinsics.from_focal(640, 480, 600)
    R = rotation_from_euler_deg(10, -5, 25)
    lm, P = synth_lm(face_model, intr, R, np.array([4, 2, 55.0]))
    rec = reconstruct_face(lm, intr, face_model)
    img = np.zeros((480, 640, 3), np.uint8)
    for name, colour in (("right", (255, 0, 0)), ("left", (0, 255, 0))):
        u, v = intr.project(rec.eye_centers_cm[name][None])[0]
        cv2.circle(img, (round(u), round(v)), 3, colour, -1)
    patch = warp_eye_patch(img, eye_patch_homography(rec, intr))
    assert patch.shape == (128, 512, 3)
    ys_r, xs_r = np.nonzero(patch[:, :, 0] > 128)
    ys_l, xs_l = np.nonzero(patch[:, :, 1] > 128)
    assert abs(ys_r.mean() - ys_l.mean()) < 1.5 and abs(ys_r.mean() - 63.5) < 2
    assert xs_r.mean() < 256 < xs_l.mean()  # subject's right eye on the left, as in the image
    assert abs((xs_r.mean() + xs_l.mean()) / 2 - 255.5) < 2
    assert abs((xs_l.mean() - xs_r.mean()) - 256) < 4  # eye distance = half the patch width


def test_frame_geometry_states(face_model, synth_lm):
    intr = Intrinsics.from_focal(640, 480, 600)
    geo = FrameGeometry(intr, face_model)
    assert geo.process(None).status == "no_face"
    lm, _ = synth_lm(face_model, intr, np.eye(3), np.array([0, 0, 60.0]))
    f = geo.process(lm, np.zeros((480, 640, 3), np.uint8))
    assert f.status == "ok" and f.eye_patch.shape == (128, 512, 3) and f.eye_features.shape == (6,)
    assert len(geo.scale) == 1
    tiny = FrameGeometry(Intrinsics.from_focal(640, 480, 100), face_model)
    lm_small, _ = synth_lm(face_model, tiny.intrinsics, np.eye(3), np.array([0, 0, 60.0]))
    f = tiny.process(lm_small)
    assert f.status == "too_small" and f.recon is None and "too small" in f.message


def test_yawed_face_gives_yaw_sign(face_model, synth_lm):
    intr = Intrinsics.from_focal(640, 480, 600)
    lm, _ = synth_lm(face_model, intr, rotation_from_euler_deg(20, 0, 0), np.array([0, 0, 60.0]))
    from webeyetrack.geometry.head_pose import euler_angles_deg

    yaw, pitch, roll = euler_angles_deg(reconstruct_face(lm, intr, face_model).R)
    assert yaw == pytest.approx(20, abs=0.01) and abs(pitch) < 0.01
