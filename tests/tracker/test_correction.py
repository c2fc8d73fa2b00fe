"""Output correction after the head steps (webeyetrack/tracker/correction.py): the closed form,
the shared vectors the JS twin is tested on, and GazeModel.adapt applying the card's correction."""

from __future__ import annotations

import json

import numpy as np
import pytest

from webeyetrack.tracker.correction import (
    OutputCorrection,
    PoseSubspace,
    ResponseMap,
    card_correction_options,
    fit_embedding_readout,
    fit_output_correction,
)
from webeyetrack.tracker.gaze_model import GazeModel, ModelError

from .conftest import TEST_MODEL
from .make_correction_vectors import OUT, PARITY, PARITY_RIDGES, build


def test_shared_vectors_are_up_to_date():
    got, want = build(), json.loads(OUT.read_text())
    assert got["parity_case"] == want["parity_case"] and len(got["cases"]) == len(want["cases"])
    for g, w in zip(got["cases"], want["cases"], strict=True):
        for k in ("mean_p", "gain", "offset"):
            np.testing.assert_allclose(g["correction"][k], w["correction"][k], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(g["corrected"], w["corrected"], rtol=1e-12, atol=1e-15)
    assert len(got["embedding_cases"]) == len(want["embedding_cases"])
    for g, w in zip(got["embedding_cases"], want["embedding_cases"], strict=True):
        for k in ("mean", "weights", "offset"):
            np.testing.assert_allclose(g["correction"]["readout"][k], w["correction"]["readout"][k], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(g["corrected"], w["corrected"], rtol=1e-9, atol=1e-12)
    assert len(got["pose_cases"]) == len(want["pose_cases"]) >= 3
    for g, w in zip(got["pose_cases"], want["pose_cases"], strict=True):
        np.testing.assert_allclose(g["correction"]["readout"]["weights"], w["correction"]["readout"]["weights"], rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(g["corrected"], w["corrected"], rtol=1e-9, atol=1e-12)


def test_fade_vectors_are_up_to_date():
    got, want = build()["fade_cases"], json.loads(OUT.read_text())["fade_cases"]
    assert len(got) == len(want) >= 2
    for g, w in zip(got, want, strict=True):
        np.testing.assert_allclose(g["correction"]["fade"]["anchor"], w["correction"]["fade"]["anchor"], rtol=1e-12)
        np.testing.assert_allclose(g["weights"], w["weights"], rtol=1e-12, atol=1e-300)
        np.testing.assert_allclose(g["corrected"], w["corrected"], rtol=1e-9, atol=1e-12)


def test_readout_fade_keeps_the_readout_near_the_calibration_pose_only():
    """At the calibration pose the faded readout is the plain one; far from it the answer is the
    gain and offset alone; in between the readout's share is the Gaussian weight."""
    rng = np.random.default_rng(3)
    t = np.repeat(rng.uniform(-0.4, 0.4, (9, 2)), 8, axis=0)
    e = t @ rng.normal(0, 1, (2, 12)) + rng.normal(0, 0.3, (len(t), 12))
    p = 0.7 * t + 0.05
    heads = np.array([0.0, 3.0, 58.0, 4.0, -2.0, 0.0]) + rng.normal(0, 0.2, (len(t), 6))
    plain = fit_output_correction(p, t, 0.003, 0.0, 8.0, e)
    faded = fit_output_correction(p, t, 0.003, 0.0, 8.0, e, readout_fade=(3.0, 5.0), head_poses=heads)
    np.testing.assert_allclose(faded.fade.anchor, heads.mean(axis=0))
    assert faded.readout == plain.readout  # the fade changes how the readout is used, not its fit
    q, qe = p[:3], e[:3]
    at = np.tile(faded.fade.anchor, (3, 1))
    np.testing.assert_allclose(faded.apply(q, qe, at), plain.apply(q, qe))
    far = at + np.array([0, 0, 30.0, 40.0, 0, 0])
    gain_offset = OutputCorrection(plain.mean_p, plain.gain, plain.offset).apply(q)
    np.testing.assert_allclose(faded.apply(q, qe, far), gain_offset, atol=1e-12)
    mid = at + np.array([3.0, 0, 0, 0, 0, 0])  # one translation scale away: weight exp(-1/2)
    np.testing.assert_allclose(faded.apply(q, qe, mid) - gain_offset, np.exp(-0.5) * (plain.apply(q, qe) - gain_offset))
    # it needs the head pose, and survives a round trip through its dict
    with pytest.raises(ValueError, match="head pose"):
        faded.apply(q, qe)
    with pytest.raises(ValueError, match="head poses"):
        fit_output_correction(p, t, 0.003, 0.0, 8.0, e, readout_fade=(3.0, 5.0))
    again = OutputCorrection.from_dict(faded.to_dict())
    np.testing.assert_allclose(again.apply(q, qe, mid), faded.apply(q, qe, mid))


def test_card_readout_fade_is_checked():
    base = {"gain_ridge": 0.003, "offset_ridge": 0, "embedding_ridge": 8}
    opts = card_correction_options({"adaptation": {"output_correction": {
        **base, "embedding_readout_fade": {"translation_cm": 3, "rotation_deg": 5}}}})
    assert opts["readout_fade"] == (3.0, 5.0)
    for bad in ({**base, "embedding_readout_fade": {"translation_cm": 0, "rotation_deg": 5}},
                {**base, "embedding_readout_fade": {"translation_cm": 3}},
                {**base, "embedding_readout_fade": 3},
                {"gain_ridge": 0.003, "offset_ridge": 0, "embedding_readout_fade": {"translation_cm": 3, "rotation_deg": 5}}):
        with pytest.raises(ValueError, match="embedding_readout_fade|translation_cm"):
            card_correction_options({"adaptation": {"output_correction": bad}})


def test_head_pose_of_input_reads_the_pose_vector():
    from webeyetrack.geometry.head_pose import euler_angles_deg, rotation_from_euler_deg
    from webeyetrack.tracker.gaze_model import head_pose_of_input, pose_vector

    R = rotation_from_euler_deg(12.0, -7.0, 3.0)
    h = head_pose_of_input(pose_vector(R, (2.0, -1.0, 55.0), 50.0), 50.0)
    np.testing.assert_allclose(h[:3], (2.0, -1.0, 55.0), atol=1e-5)
    np.testing.assert_allclose(h[3:], euler_angles_deg(R), atol=1e-4)


def test_response_vectors_are_up_to_date():
    got, want = build()["response_cases"], json.loads(OUT.read_text())["response_cases"]
    assert len(got) == len(want) >= 3
    for g, w in zip(got, want, strict=True):
        np.testing.assert_allclose(g["mapped"], w["mapped"], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(g["corrected"], w["corrected"], rtol=1e-9, atol=1e-12)


def test_response_map_inverts_the_mean_response_and_keeps_slope_one_outside():
    m = ResponseMap(((-0.3, 0.0, 0.25), (-0.2, 0.1, 0.3)), ((-0.4, 0.0, 0.4), (-0.3, 0.0, 0.3)))
    np.testing.assert_allclose(m.apply([[-0.3, -0.2], [0.0, 0.1], [0.25, 0.3]]), [[-0.4, -0.3], [0.0, 0.0], [0.4, 0.3]])
    np.testing.assert_allclose(m.apply([0.125, 0.2]), [0.2, 0.15])  # halfway along a segment
    np.testing.assert_allclose(m.apply([[0.35, -0.5], [-0.5, 0.5]]), [[0.5, -0.6], [-0.6, 0.5]])  # beyond: shifted, not stretched
    assert ResponseMap.from_dict(m.to_dict()) == m
    for bad in (((0.0, 0.0), (0.0, 1.0)), ((0.1,), (0.0,)), ((0.0, float("nan")), (0.0, 1.0))):
        with pytest.raises(ValueError, match="response map"):
            ResponseMap((bad[0], (0.0, 1.0)), (bad[1], (0.0, 1.0)))
    with pytest.raises(ValueError, match="response map"):
        ResponseMap.from_dict({"x": {"pred": [0, 1]}})


def test_response_map_undoes_a_bend_that_the_gain_cannot():
    """A head whose answers bend toward the edges, calibrated on a 3 x 3 grid at +-0.4: with the
    gain alone the interior dots are overshot; with the bend's inverse first they are not."""
    bend = lambda v: 0.42 * np.tanh(v / 0.42)  # noqa: E731
    grid = np.array([[x, y] for y in (-0.4, 0.0, 0.4) for x in (-0.4, 0.0, 0.4)])
    t = np.repeat(grid, 10, axis=0)
    p = bend(t + 0.05)  # a person's offset (kappa), then the head's bend
    knots = np.linspace(-0.5, 0.5, 21)
    rmap = ResponseMap((tuple(bend(knots)),) * 2, (tuple(knots),) * 2)
    plain = fit_output_correction(p, t, 0.003, 0.0)
    mapped = fit_output_correction(p, t, 0.003, 0.0, response_map=rmap)
    q = np.array([[x, y] for y in (-0.25, 0.25) for x in (-0.25, 0.25)])
    err_plain = np.abs(plain.apply(bend(q + 0.05)) - q).max()
    err_mapped = np.abs(mapped.apply(bend(q + 0.05)) - q).max()
    assert err_plain > 0.01 and err_mapped < 0.2 * err_plain, (err_plain, err_mapped)
    assert OutputCorrection.from_dict(mapped.to_dict()) == mapped
    card = {"adaptation": {"output_correction": {"gain_ridge": 0.003, "offset_ridge": 0.0, "response_map": rmap.to_dict()}}}
    assert card_correction_options(card)["response_map"] == rmap


def test_response_knots_recover_a_known_compression():
    from webeyetrack.training.blazegaze.response_map import response_knots

    rng = np.random.default_rng(3)
    n = 4000
    t = rng.uniform(-0.45, 0.45, (n, 2))
    subjects = np.array([f"s{i % 20}" for i in range(n)])
    person = {s: rng.normal(0, 0.05, 2) for s in set(subjects)}
    p = 0.42 * np.tanh(t / 0.42) + np.array([person[s] for s in subjects]) + rng.normal(0, 0.03, t.shape)
    k = response_knots(p, t, subjects)
    for ax in "xy":
        kt, kp = np.array(k[ax]["target"]), np.array(k[ax]["pred"])
        assert (np.diff(kp) > 0).all() and len(kt) >= 8
        np.testing.assert_allclose(kp, 0.42 * np.tanh(kt / 0.42), atol=0.012)
    with pytest.raises(ValueError, match="2 bins"):
        response_knots(p[:20], t[:20], subjects[:20])


def test_embedding_readout_finds_what_the_head_missed():
    """A person whose answers miss a part of the target that the embedding carries linearly: the
    readout recovers it on new frames, the gain and offset alone cannot; a huge ridge is no readout."""
    rng = np.random.default_rng(5)
    tj = rng.uniform(-0.4, 0.4, (9, 2))
    t = np.repeat(tj, 12, axis=0)
    dim = 32
    mix = rng.normal(0, 1, (2, dim))
    base = rng.normal(0, 1, dim)
    e = t @ mix + base + rng.normal(0, 0.2, (len(t), dim))
    p = t * np.array([1.0, 0.0]) + 0.1  # the head answers nothing vertically
    plain = fit_output_correction(p, t, 0.003, 0.0)
    read = fit_output_correction(p, t, 0.003, 0.0, 1.0, e)
    qt = rng.uniform(-0.4, 0.4, (50, 2))
    qe = qt @ mix + base + rng.normal(0, 0.2, (50, dim))
    qp = qt * np.array([1.0, 0.0]) + 0.1
    err_plain = np.abs(plain.apply(qp) - qt)[:, 1].mean()
    err_read = np.abs(read.apply(qp, qe) - qt)[:, 1].mean()
    assert err_read < 0.25 * err_plain, (err_read, err_plain)
    huge = fit_output_correction(p, t, 0.003, 0.0, 1e12, e)
    np.testing.assert_allclose(huge.apply(qp, qe), plain.apply(qp), atol=1e-9)
    # the ridge means the same for any number of frames per dot: every other frame gives nearly the
    # same readout
    half = fit_output_correction(p[::2], t[::2], 0.003, 0.0, 1.0, e[::2])
    assert np.abs(half.apply(qp, qe) - read.apply(qp, qe)).max() < 0.02
    with pytest.raises(ValueError, match="embedding"):
        read.apply(qp)
    # a floor below the embeddings' own variance changes nothing
    low = fit_output_correction(p, t, 0.003, 0.0, 1.0, e, 1e-9)
    np.testing.assert_allclose(low.apply(qp, qe), read.apply(qp, qe), atol=1e-12)
    with pytest.raises(ValueError, match="embeddings"):
        fit_output_correction(p, t, 0.003, 0.0, 1.0)
    # past READOUT_MAX_SAMPLES the fit uses an evenly spaced subset, the same one in both languages
    from webeyetrack.tracker.correction import READOUT_MAX_SAMPLES, readout_sample_indices

    idx = readout_sample_indices(1000)
    assert len(idx) == READOUT_MAX_SAMPLES and idx[0] == 0 and idx[-1] < 1000 and np.all(np.diff(idx) > 0)
    assert list(readout_sample_indices(5)) == [0, 1, 2, 3, 4]
    # round trip through a dict (IndexedDB / worker messages)
    again = OutputCorrection.from_dict(json.loads(json.dumps(read.to_dict())))
    np.testing.assert_allclose(again.apply(qp, qe), read.apply(qp, qe))
    assert OutputCorrection.from_dict(plain.to_dict()).readout is None


def test_unregularised_fit_undoes_an_affine_distortion_exactly():
    rng = np.random.default_rng(0)
    t = rng.uniform(-0.4, 0.4, (9, 2))
    p = t * np.array([0.55, 0.8]) + np.array([0.2, -0.07])  # compressed, shifted answers
    c = fit_output_correction(p, t, 0.0, 0.0)
    np.testing.assert_allclose(c.apply(p), t, atol=1e-12)
    q = rng.uniform(-0.5, 0.5, (5, 2))
    np.testing.assert_allclose(c.apply(q * np.array([0.55, 0.8]) + np.array([0.2, -0.07])), q, atol=1e-12)


def test_ridges_shrink_toward_no_change():
    rng = np.random.default_rng(1)
    t = rng.uniform(-0.4, 0.4, (20, 2))
    p = 0.5 * t + 0.1
    full = fit_output_correction(p, t, 0.0, 0.0)
    half = fit_output_correction(p, t, 0.0, 1.0)
    np.testing.assert_allclose(np.asarray(half.offset), np.asarray(full.offset) / 2)
    big = fit_output_correction(p, t, 1e9, 1e9)
    np.testing.assert_allclose(big.apply(p), p, atol=1e-8)
    # one sample: a pure offset (no spread to fit a gain on), even without a gain ridge
    one = fit_output_correction(p[:1], t[:1], 0.0, 0.0)
    assert one.gain == (0.0, 0.0)
    np.testing.assert_allclose(one.apply(p[:1]), t[:1])
    # one dot of many frames: no gain from within-dot noise, only the offset
    rng = np.random.default_rng(2)
    t1 = np.repeat([[0.3, -0.2]], 12, axis=0)
    p1 = 0.5 * t1 + rng.normal(0, 0.02, t1.shape)
    c1 = fit_output_correction(p1, t1, 0.0, 0.0)
    assert c1.gain == (0.0, 0.0)
    np.testing.assert_allclose(c1.apply(p1).mean(axis=0), t1[0])
    # the gain comes from dot means: frame noise within dots does not change it
    tj = rng.uniform(-0.4, 0.4, (9, 2))
    t9 = np.repeat(tj, 10, axis=0)
    noise = rng.normal(0, 0.05, t9.shape)
    noise -= np.repeat(noise.reshape(9, 10, 2).mean(axis=1), 10, axis=0)  # zero mean within each dot
    clean = fit_output_correction(np.repeat(0.6 * tj, 10, axis=0), t9, 0.0, 0.0)
    noisy = fit_output_correction(0.6 * t9 + noise, t9, 0.0, 0.0)
    np.testing.assert_allclose(noisy.gain, clean.gain, atol=1e-12)
    np.testing.assert_allclose(noisy.gain, [1 / 0.6 - 1] * 2, atol=1e-12)
    with pytest.raises(ValueError, match="non-empty"):
        fit_output_correction(np.zeros((0, 2)), np.zeros((0, 2)), 0.0, 0.0)
    assert OutputCorrection.from_dict(full.to_dict()) == full and OutputCorrection.from_dict(None) is None


def test_variance_floor_keeps_a_still_face_from_reading_noise_as_gaze():
    """A face that does not follow the dots (a still photo): its embeddings differ only by small
    frame noise. The relative ridge alone scales with that noise and fits the targets from it, so
    new frames of the same still face jump by a fair part of the screen; a floor at a real
    calibration's variance shrinks that readout to almost nothing."""
    rng = np.random.default_rng(11)
    dim = 32
    t = np.repeat(rng.uniform(-0.4, 0.4, (9, 2)), 12, axis=0)
    base = rng.normal(0, 1, dim)
    e = base + rng.normal(0, 0.01, (len(t), dim))  # noise variance 1e-4, no gaze
    p = np.full(t.shape, 0.05)
    q = base + rng.normal(0, 0.01, (200, dim))  # later frames of the same still face
    qp = np.full((200, 2), 0.05)
    plain = fit_output_correction(p, t, 0.003, 0.0)
    relative = fit_output_correction(p, t, 0.003, 0.0, 8.0, e)
    floored = fit_output_correction(p, t, 0.003, 0.0, 8.0, e, 0.01)  # a real calibration's variance
    spread = lambda c: np.std(c.apply(qp, q), axis=0).max()  # noqa: E731
    assert spread(relative) > 0.005, spread(relative)
    assert spread(floored) < 0.1 * spread(relative), (spread(floored), spread(relative))
    np.testing.assert_allclose(floored.apply(qp, q).mean(axis=0), plain.apply(qp).mean(axis=0), atol=0.01)
    with pytest.raises(ValueError, match="variance_floor"):
        fit_output_correction(p, t, 0.003, 0.0, 8.0, e, -1.0)


def test_card_options_are_checked():
    assert card_correction_options({"adaptation": {}}) is None
    assert card_correction_options({"adaptation": {"output_correction": {"gain_ridge": 0.01, "offset_ridge": 0}}}) == {
        "gain_ridge": 0.01, "offset_ridge": 0.0, "embedding_ridge": None, "embedding_variance_floor": 0.0}
    assert card_correction_options({"adaptation": {"output_correction": {
        "gain_ridge": 0.01, "offset_ridge": 0, "embedding_ridge": 8, "embedding_variance_floor": 2e-5}}}) == {
        "gain_ridge": 0.01, "offset_ridge": 0.0, "embedding_ridge": 8.0, "embedding_variance_floor": 2e-5}
    for bad in ({"gain_ridge": -1, "offset_ridge": 0}, {"gain_ridge": "x", "offset_ridge": 0}, {"offset_ridge": 0},
                {"gain_ridge": 0, "offset_ridge": 0, "embedding_ridge": 0},
                {"gain_ridge": 0, "offset_ridge": 0, "embedding_ridge": "big"},
                {"gain_ridge": 0, "offset_ridge": 0, "embedding_ridge": 8, "embedding_variance_floor": -1e-5},
                {"gain_ridge": 0, "offset_ridge": 0, "embedding_ridge": 8, "embedding_variance_floor": "x"}):
        with pytest.raises(ValueError, match="output_correction"):
            card_correction_options({"adaptation": {"output_correction": bad}})


def _pose_subspace(rng, dim, rank):
    q, _ = np.linalg.qr(rng.normal(size=(dim, rank)))
    return PoseSubspace(tuple(q.T.reshape(-1)), tuple(rng.uniform(0.5, 2.0, rank)))


def test_pose_penalty_is_the_penalised_least_squares_in_dual_form():
    """The dual form with A = ridge s I + mu P equals the primal solution of
    |Xc W - R|^2 + N (ridge s |W|^2 + mu tr(W^T P W)); mu = 0 is the plain readout."""
    rng = np.random.default_rng(21)
    n, dim = 50, 20
    x, r = rng.normal(size=(n, dim)), rng.normal(size=(n, 2))
    ps = _pose_subspace(rng, dim, 5)
    got = np.asarray(fit_embedding_readout(x, r, 2.0, 0.0, ps, 1.5).weights).reshape(-1, 2)
    xc = x - x.mean(axis=0)
    s = np.trace(xc @ xc.T) / (n * dim)
    u, v = ps.arrays
    want = np.linalg.solve(xc.T @ xc + n * (2.0 * s * np.eye(dim) + 1.5 * u.T @ np.diag(v) @ u), xc.T @ (r - r.mean(axis=0)))
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
    plain = fit_embedding_readout(x, r, 2.0)
    np.testing.assert_array_equal(fit_embedding_readout(x, r, 2.0, 0.0, ps, 0.0).weights, plain.weights)
    with pytest.raises(ValueError, match="pose"):
        fit_embedding_readout(x, r, 2.0, 0.0, None, 1.0)
    with pytest.raises(ValueError, match="pose"):
        fit_embedding_readout(x[:, :10], r, 2.0, 0.0, ps, 1.0)


def test_pose_penalty_keeps_a_head_movement_out_of_the_answer():
    """The embedding carries the target (what the head missed) and, in other directions, where the
    head is. A calibration with the head still cannot tell the readout to ignore the head
    directions, but those directions are correlated with the target there by chance (a few frames
    of sway); after the head moves, the plain readout's answer shifts with them, the penalised one
    does not, and both still read the target."""
    rng = np.random.default_rng(8)
    dim, rank = 40, 4
    ps = _pose_subspace(rng, dim, rank)
    u, _ = ps.arrays
    gaze_dirs = np.linalg.qr(np.concatenate([u.T, rng.normal(size=(dim, 2))], axis=1))[0][:, rank:].T  # orthogonal to U
    tj = rng.uniform(-0.4, 0.4, (9, 2))
    t = np.repeat(tj, 10, axis=0)
    sway = 0.3 * np.repeat(rng.normal(size=(9, rank)), 10, axis=0)  # the head's sway, per dot, in the pose directions
    e = t @ gaze_dirs + sway @ u + rng.normal(0, 0.05, (len(t), dim))
    p = 0.5 * t
    plain = fit_output_correction(p, t, 0.003, 0.0, 1.0, e)
    pen = fit_output_correction(p, t, 0.003, 0.0, 1.0, e, 0.0, ps, 4.0)
    qt = rng.uniform(-0.4, 0.4, (50, 2))
    qe = qt @ gaze_dirs + rng.normal(0, 0.05, (50, dim))
    moved = qe + 2.0 * u[0]  # the head has moved
    shift = lambda c: np.abs(c.apply(0.5 * qt, moved) - c.apply(0.5 * qt, qe)).mean()  # noqa: E731
    err = lambda c: np.abs(c.apply(0.5 * qt, qe) - qt).mean()  # noqa: E731
    assert shift(pen) < 0.3 * shift(plain), (shift(pen), shift(plain))
    assert err(pen) < 1.2 * err(plain) + 0.01, (err(pen), err(plain))


def test_card_pose_subspace_is_checked():
    rng = np.random.default_rng(3)
    ps = _pose_subspace(rng, 6, 2)
    oc = {"gain_ridge": 0.003, "offset_ridge": 0, "embedding_ridge": 8, "embedding_pose_weight": 1.0,
          "embedding_pose_subspace": ps.to_dict()}
    opts = card_correction_options({"adaptation": {"output_correction": oc}})
    assert opts["embedding_pose_weight"] == 1.0
    np.testing.assert_allclose(opts["embedding_pose_subspace"].arrays[0], ps.arrays[0])
    for bad in ({**oc, "embedding_pose_weight": -1}, {**oc, "embedding_pose_subspace": None}, {**oc, "embedding_ridge": None},
                {**oc, "embedding_pose_subspace": {"basis": [[1, 0], [1, 0]], "variances": [1, 1]}},
                {**oc, "embedding_pose_subspace": {"basis": [[1, 0]], "variances": [1, 1]}}):
        with pytest.raises(ValueError, match="output_correction|pose subspace"):
            card_correction_options({"adaptation": {"output_correction": bad}})


def test_adapt_fits_the_cards_correction_on_the_adapted_head():
    """From the parity fixture's start weights and samples, adapt() ends at the fixture's head and
    then at the correction the shared vectors state for its answers (what the JS test checks too)."""
    fx = json.loads(PARITY.read_text())["adaptation"]
    model = GazeModel(TEST_MODEL)
    model.initial_head = [np.asarray(w, np.float32) for w in fx["start_weights"]]
    model.card = {**model.card, "adaptation": {**model.card["adaptation"], "learning_rate": fx["learning_rate"],
                                               "steps": fx["steps"]}}
    model.correction_options = {"gain_ridge": PARITY_RIDGES[0], "offset_ridge": PARITY_RIDGES[1]}
    r = model.adapt(np.array(fx["embedding"]), np.array(fx["head_pose"]), np.array(fx["target"]))
    want = json.loads(OUT.read_text())
    want = want["cases"][want["parity_case"]]["correction"]
    for k in ("mean_p", "gain", "offset"):
        np.testing.assert_allclose(getattr(r.correction, k), want[k], atol=2e-6)
    # predict() answers the corrected point, and the correction lowers the calibration error
    emb, pose, tgt = np.array(fx["embedding"]), np.array(fx["head_pose"]), np.array(fx["target"])
    pred = np.array([model.predict(e, p) for e, p in zip(emb, pose, strict=True)])
    np.testing.assert_allclose(pred, r.correction.apply(np.array(fx["final_pred"])), atol=2e-6)
    assert np.mean(np.sum((pred - tgt) ** 2, 1)) < fx["final_loss"]
    model.reset_head()
    assert model.correction is None and not model.personalised
    with pytest.raises(ModelError, match="output_correction"):
        from webeyetrack.tracker.gaze_model import check_card

        check_card({**model.card, "adaptation": {**model.card["adaptation"], "output_correction": {"gain_ridge": -1,
                                                                                                  "offset_ridge": 0}}})


def test_adapt_anchors_a_readout_fade_at_the_calibration_head_pose():
    """With a fade in the card, adapt() anchors it at the samples' mean head pose (read out of the
    head input) and predict() reads each frame's pose: far from calibration only gain and offset act."""
    from webeyetrack.tracker.gaze_model import head_pose_of_input

    fx = json.loads(PARITY.read_text())["adaptation"]
    model = GazeModel(TEST_MODEL)
    model.correction_options = {"gain_ridge": 0.003, "offset_ridge": 0.0, "embedding_ridge": 8.0,
                                "embedding_variance_floor": 0.0, "readout_fade": (3.0, 5.0)}
    emb, pose = np.array(fx["embedding"]), np.array(fx["head_pose"])
    r = model.adapt(emb, pose, np.array(fx["target"]))
    np.testing.assert_allclose(r.correction.fade.anchor, head_pose_of_input(pose, model.pose_scale_cm).mean(axis=0))
    far = pose[0].copy()
    far[11] += 30.0 / model.pose_scale_cm
    corr, model.correction = model.correction, None
    raw = model.predict(emb[0], far)
    model.correction = corr
    np.testing.assert_allclose(model.predict(emb[0], far), OutputCorrection(corr.mean_p, corr.gain, corr.offset).apply(raw), atol=1e-9)
    # with scales too wide to fade anything the same readout does act (the check above is not vacuous;
    # the fixture's head inputs are random, so even its own samples lie far from their mean pose)
    import dataclasses

    model.correction = dataclasses.replace(corr, fade=dataclasses.replace(corr.fade, translation_cm=1e6, rotation_deg=1e6))
    plain = OutputCorrection(corr.mean_p, corr.gain, corr.offset).apply(raw)
    assert np.hypot(*(np.array(model.predict(emb[0], far)) - plain)) > 1e-4
