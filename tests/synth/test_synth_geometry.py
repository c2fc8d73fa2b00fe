"""Label geometry of the synthetic renders (issue #3): the labels must be exactly consistent."""

from __future__ import annotations

import math

import numpy as np
import pytest
from webeyetrack.training.synth.identity import make_subject
from webeyetrack.training.synth.render import IRIS_IDS, render
from webeyetrack.training.synth.scene import CameraRanges, FrameSampler, PoseRanges, head_pose_for

from webeyetrack.geometry.camera import Intrinsics
from webeyetrack.geometry.face_model import FaceModel
from webeyetrack.geometry.head_pose import weighted_procrustes
from webeyetrack.geometry.screen import Screen

SMALL = CameraRanges(sizes=((320, 240),))


@pytest.fixture(scope="module")
def frames():
    sampler = FrameSampler(seed=5, n_subjects=4, cameras=SMALL, degradation=0.0,
                           poses=PoseRanges(yaw=(-25, 25), pitch=(-15, 15), distance=(45, 70)))
    return [sampler.sample(frame=f"{i}.png") for i in range(4)]


def _intr(lab):
    return Intrinsics(lab["focal_px"], lab["focal_px"], *lab["principal_px"], lab["width"], lab["height"])


def test_projected_3d_points_reproduce_2d_labels(frames):
    for _img, lab, res in frames:
        intr = _intr(lab)
        np.testing.assert_allclose(intr.project(res.mesh_cm), np.asarray(lab["mesh_px"]), atol=0.01)
        for side in ("right", "left"):
            centre = res.mesh_cm[IRIS_IDS[side][0]]
            np.testing.assert_allclose(intr.project(centre[None])[0], lab["iris_px"][side], atol=0.002)
        # The rigid (non-eyelid) mesh is the subject's head-frame mesh under the labelled pose.
        subj = make_subject(lab["identity"], lab["variation"])
        R, t = np.asarray(lab["head_R"]), np.asarray(lab["head_t_cm"])
        rigid = [4, 1, 10, 152, 33, 133, 362, 263, 127, 356]
        np.testing.assert_allclose(subj.vertices[rigid] @ R.T + t, res.mesh_cm[rigid], atol=1e-3)


def test_head_pose_label_is_in_the_estimators_head_frame(frames):
    fm = FaceModel.load()
    sel = fm.procrustes_ids
    for _img, lab, res in frames:
        R, s, t = weighted_procrustes(fm.vertices[sel], res.mesh_cm[sel], fm.procrustes_weights)
        np.testing.assert_allclose(R, np.asarray(lab["head_R"]), atol=1e-5)
        np.testing.assert_allclose(t, np.asarray(lab["head_t_cm"]), atol=1e-3)
        assert 0.8 < s < 1.25


def test_target_lies_on_the_screen_plane(frames):
    for _img, lab, _res in frames:
        screen = Screen(lab["screen"]["width_cm"], lab["screen"]["height_cm"],
                        camera_offset_cm=lab["screen"]["camera_offset_cm"])
        tc = np.asarray(lab["target_camera_cm"])
        assert abs(tc[2]) < 1e-9
        assert -0.5 <= lab["target_norm"][0] <= 0.5 and -0.5 <= lab["target_norm"][1] <= 0.5
        np.testing.assert_allclose(screen.norm_to_cm(lab["target_norm"]), lab["target_cm"], atol=1e-4)
        np.testing.assert_allclose(screen.camera_to_norm(tc), lab["target_norm"], atol=1e-5)


def test_gaze_rays_from_the_eye_centres_hit_the_target(frames):
    for _img, lab, _res in frames:
        screen = Screen(lab["screen"]["width_cm"], lab["screen"]["height_cm"],
                        camera_offset_cm=lab["screen"]["camera_offset_cm"])
        for side in ("right", "left"):
            c, g = np.asarray(lab["eye_centers_cm"][side]), np.asarray(lab["gaze_dir"][side])
            assert abs(np.linalg.norm(g) - 1) < 1e-5
            np.testing.assert_allclose(screen.ray_to_norm(c, g), lab["target_norm"], atol=1e-4)
        # Vergence: the two visual axes are not parallel (they meet at the target).
        gr, gl = (np.asarray(lab["gaze_dir"][s]) for s in ("right", "left"))
        assert math.degrees(math.acos(np.clip(gr @ gl, -1, 1))) > 1.0


def test_kappa_separates_visual_and_optical_axes(frames):
    for _img, lab, _res in frames:
        for side in ("right", "left"):
            kh, kv = lab["kappa_eye_deg"][side]
            g, o = (np.asarray(lab[k][side]) for k in ("gaze_dir", "optical_axis"))
            ang = math.degrees(math.acos(np.clip(g @ o, -1, 1)))
            assert ang == pytest.approx(math.degrees(math.acos(math.cos(math.radians(kh)) * math.cos(math.radians(kv)))), abs=1e-3)


def _render(subject, target, blink=0.0):
    intr = Intrinsics.from_focal(320, 240, 300)
    R, t = head_pose_for(subject, 5.0, -3.0, 0.0, np.array([0.0, 5.0, 50.0]))
    return render(subject, intr, R, t, np.asarray(target, float), blink=blink), R, t


def test_blink_hides_the_eyeballs_and_upper_lid_follows_gaze():
    subj = make_subject("astronaut", 2)
    open_, R, t = _render(subj, [0, 10, 0])
    closed, _, _ = _render(subj, [0, 10, 0], blink=1.0)
    assert min(open_.extras["eye_pixels"].values()) > 20
    assert max(closed.extras["eye_pixels"].values()) <= 3
    up, _, _ = _render(subj, [0, -25, 0])
    down, _, _ = _render(subj, [0, 30, 0])
    lid = subj.eyes["right"].upper[4]
    y_up = (R.T @ (up.mesh_cm[lid] - t))[1]
    y_down = (R.T @ (down.mesh_cm[lid] - t))[1]
    assert y_up < y_down - 0.1  # head y points down: looking up raises the lid


def test_same_seed_same_frames():
    a = FrameSampler(seed=11, n_subjects=2, cameras=SMALL).sample()
    b = FrameSampler(seed=11, n_subjects=2, cameras=SMALL).sample()
    assert a[1] == b[1]
    np.testing.assert_array_equal(a[0], b[0])


def test_person_specific_eye_parameters_have_the_literature_spread():
    # kappa and eyeball size are what calibration must correct: they must vary between people
    # (about 1.5 deg per axis), between a person's two eyes, and stay in the physiological range.
    from webeyetrack.training.synth.identity import KAPPA_EYE_SD_DEG, KAPPA_H_DEG, KAPPA_V_DEG, Variation

    vs = [Variation.sample(i, "astronaut", seed=3) for i in range(1, 401)]
    kh = np.array([v.kappa_deg[0] for v in vs])
    kv = np.array([v.kappa_deg[1] for v in vs])
    d = np.array([np.subtract(*v.kappa_eye_deg) for v in vs])  # right - left deviation
    r = np.array([v.eyeball_radius_cm for v in vs])
    assert kh.mean() == pytest.approx(KAPPA_H_DEG[0], abs=0.3) and 1.1 < kh.std() < 1.7
    assert kv.mean() == pytest.approx(KAPPA_V_DEG[0], abs=0.3) and 1.1 < kv.std() < 1.7
    assert d.std(axis=0) == pytest.approx([KAPPA_EYE_SD_DEG * math.sqrt(2)] * 2, rel=0.2)
    assert 1.05 <= r.min() and r.max() <= 1.35 and 0.03 < r.std() < 0.07


def test_every_sampled_screen_lies_inside_the_model_screen():
    # dataset labels are normalised on the model's virtual screen; every participant screen the
    # engine draws (13-27 in laptops and monitors) must fit inside it, so labels stay in range
    from webeyetrack.training.synth.scene import ScreenRanges, model_screen

    rng = np.random.default_rng(0)
    ms = model_screen()
    widths = []
    for _ in range(500):
        s = ScreenRanges().sample(rng)
        corners = ms.camera_to_norm(s.norm_to_camera(np.array([[-0.5, -0.5], [0.5, 0.5]])))
        assert np.all(np.abs(corners) <= 0.5 + 1e-9), (s, corners)
        widths.append(s.width_cm)
    assert min(widths) < 30 and max(widths) > 57  # 13 in laptops to 27 in monitors


def test_training_refuses_targets_normalised_on_another_screen():
    from webeyetrack.training.blazegaze.config import load_config
    from webeyetrack.training.blazegaze.stage1 import check_label_screen

    cfg = load_config()
    ok = {"generator": {"label_screen": dict(cfg.data.output_screen)}}
    check_label_screen(cfg, [ok, {"format": "x"}])
    with pytest.raises(ValueError, match="output_screen"):
        check_label_screen(cfg, [{"generator": {"version": "synth-1"}}])  # old sets: the 34 x 19 screen


def test_stroke_ink_follows_its_width_below_a_pixel_step():
    """The glasses' rims are drawn as coverage: ink in proportion to the width, no whole-pixel steps."""
    from webeyetrack.training.synth.render import _stroke

    line = [(np.array([[10.0, 20.0], [90.0, 20.0]]), False)]
    ink = {}
    for w in (0.6, 1.2, 1.45, 1.55, 2.0, 3.1):
        img = np.full((40, 100, 3), 200, np.uint8)
        _stroke(img, line, (0, 0, 0), w)
        ink[w] = float((200 - img[..., 0].astype(float)).sum() / 200.0)  # pixels of full ink
    for w, v in ink.items():
        assert v == pytest.approx(80 * w, rel=0.12), (w, v)  # an 80 px line w px wide
    assert ink[1.55] / ink[1.45] == pytest.approx(1.55 / 1.45, rel=0.06)  # cv2.polylines: 2 px vs 1 px


def test_glasses_rim_ink_falls_smoothly_with_distance():
    """Rendered rims: ink per frame ~ 1 / z^2 (length and width both ~ 1 / z) across the distance at
    which a whole-pixel thickness would fall from 2 px to 1 px (painted101-v202's rims, 0.173 cm)."""
    from dataclasses import replace

    from webeyetrack.training.synth.identity import parse_subject

    subj = parse_subject("painted101-v202")
    assert subj.variation.glasses and subj.variation.glasses["thickness_cm"] == pytest.approx(0.173, abs=0.001)
    bare = replace(subj, variation=replace(subj.variation, glasses=None))
    intr = Intrinsics.from_fov(640, 480, 60.0)
    ink = {}
    for z in (60.0, 66.0):
        t = np.array([0.0, 4.0, z])
        target = np.array([0.0, -2.0, 0.0])
        img = [render(s, intr, np.eye(3), t, target).image.astype(float) for s in (subj, bare)]
        ink[z] = float(np.abs(img[0] - img[1]).sum())
    # the rim crosses 1.5 px between 60 and 66 cm (fx 554 px): a rounded thickness halves the ink
    assert ink[60.0] / ink[66.0] == pytest.approx((66.0 / 60.0) ** 2, rel=0.15)


def test_glasses_sit_as_real_frames_do():
    """Renderer version 4: lenses of real size around the whole eye opening (both corners inside
    the rim), the bridge as drawn, and arms that start outside the eye and run back to the ear."""
    from matplotlib.path import Path as Outline
    from webeyetrack.training.synth.identity import parse_subject
    from webeyetrack.training.synth.render import glasses_geometry

    for name in ("painted101-v202", "painted105-v206", "astronaut-v202"):
        subj = parse_subject(name)
        g = subj.variation.glasses
        if g is None:
            continue
        assert 4.0 <= g["width_cm"] <= 5.8 and 1.4 <= g["bridge_cm"] <= 2.3
        geo = glasses_geometry(subj)
        corners = {"right": (33, 133), "left": (362, 263)}  # MediaPipe: outer, inner / inner, outer
        for side, (a, b) in corners.items():
            rim = Outline(geo["rims"][side][:, :2])
            for k in (a, b):
                assert rim.contains_point(subj.vertices[k, :2]), (name, side, k)
            # the hinge is beyond the eye's outer corner, the ear beyond the hinge and 9 cm back
            outer = subj.vertices[a if side == "right" else b, 0]
            h, e = geo["hinges"][side], geo["ears"][side]
            assert abs(h[0]) > abs(outer) and abs(e[0]) > abs(h[0]) and e[2] - h[2] == pytest.approx(9.0)
        # the bridge size is the narrowest gap between the lenses, as printed on a frame
        gap = geo["rims"]["left"][:, 0].min() - geo["rims"]["right"][:, 0].max()
        assert gap == pytest.approx(g["bridge_cm"], abs=0.01)
