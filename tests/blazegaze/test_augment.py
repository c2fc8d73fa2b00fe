"""Stage-1 patch augmentation: the appearance options (issue #13) do what they say, and a config
without them augments exactly as before."""

from __future__ import annotations

import numpy as np
import pytest
from webeyetrack.training.blazegaze.config import Config

tf_mod = pytest.importorskip("tensorflow")


def _patches(b=16):
    rng = np.random.default_rng(0)
    x = rng.uniform(0.2, 0.8, (b, 16, 32, 3)).astype(np.float32)
    x[..., 0] *= 1.1  # a reddish, skin-like patch: channels differ
    return tf_mod.constant(np.clip(x, 0, 1))


def _run(cfg, x, seed=3):
    from webeyetrack.training.blazegaze.stage1 import _augment

    tf_mod.random.set_seed(seed)
    return [t.numpy() for t in _augment(tf_mod, x, cfg)]


def _plain(**kw):
    cfg = Config()
    s = cfg.stage1
    s.brightness = s.contrast = s.noise_std = 0.0
    s.max_shift_px = 0
    for k, v in kw.items():
        setattr(s, k, v)
    return cfg


def test_defaults_leave_the_appearance_options_off():
    s = Config().stage1
    assert (s.colour_gain, s.saturation, s.gamma, s.blur_prob) == (0.0, 0.0, 0.0, 0.0)


def test_no_augmentation_returns_the_patch():
    x = _patches()
    noisy, clean = _run(_plain(), x)
    np.testing.assert_allclose(clean, x.numpy(), atol=1e-6)
    np.testing.assert_allclose(noisy, x.numpy(), atol=1e-6)


def test_colour_gain_changes_channels_independently():
    x = _patches()
    _, out = _run(_plain(colour_gain=0.3), x)
    ratio = out.mean(axis=(1, 2)) / x.numpy().mean(axis=(1, 2))  # (B, 3) per-channel gains
    assert np.all(ratio > 0.69) and np.all(ratio < 1.31)
    assert np.std(ratio[:, 0] - ratio[:, 1]) > 0.05  # not one gain for all channels


def test_full_desaturation_reaches_gray_and_gamma_and_blur_change_the_patch():
    x = _patches()
    # saturation 1: weights up to 1; with many patches some come close to gray
    _, out = _run(_plain(saturation=1.0), _patches(64))
    spread = out.std(axis=-1).mean(axis=(1, 2))
    assert spread.min() < 0.25 * _patches(64).numpy().std(axis=-1).mean()
    _, g = _run(_plain(gamma=0.5), x)
    assert np.abs(g - x.numpy()).max() > 0.02 and g.min() >= 0 and g.max() <= 1
    _, bl = _run(_plain(blur_prob=1.0), x)
    # a blur lowers the pixel-to-pixel variation inside the patch
    assert np.abs(np.diff(bl, axis=2)).mean() < 0.8 * np.abs(np.diff(x.numpy(), axis=2)).mean()
    _, none = _run(_plain(blur_prob=1e-9), x)
    np.testing.assert_allclose(none, x.numpy(), atol=1e-6)


def _eye_patches(b=16, h=64, w=256):
    """Smooth skin-like patches of the eye patch's aspect (4:1) with a dark disc at each eye."""
    rng = np.random.default_rng(1)
    x = np.ones((b, h, w, 3), np.float32) * rng.uniform(0.4, 0.7, (b, 1, 1, 3)).astype(np.float32)
    yy, xx = np.mgrid[:h, :w]
    for cx in (w / 4, 3 * w / 4):
        x[:, (xx - cx) ** 2 + (yy - h / 2) ** 2 < (h / 8) ** 2] = 0.15
    return tf_mod.constant(x)


def test_frames_off_or_at_probability_zero_leave_the_patch():
    from webeyetrack.training.blazegaze.occluders import draw_frames

    x = _eye_patches()
    np.testing.assert_allclose(draw_frames(tf_mod, x, 0.0).numpy(), x.numpy(), atol=1e-6)
    assert Config().stage1.frames_prob == 0.0


def test_frames_are_thin_lines_that_leave_the_eyes_visible():
    from webeyetrack.training.blazegaze.occluders import draw_frames

    x = _eye_patches(64)
    tf_mod.random.set_seed(5)
    y = draw_frames(tf_mod, x, 1.0).numpy()
    d = np.abs(y - x.numpy()).max(axis=-1)  # (B, H, W)
    inked = (d > 0.02).mean(axis=(1, 2))  # fraction of each patch the frames cover
    assert np.all(inked > 0.002), "every patch gets frames at probability 1"
    # beyond the lens tint (at most 8 % of the way to white, < 0.05 here) only lines are drawn
    assert np.all((d > 0.05).mean(axis=(1, 2)) < 0.35), "rims, bridge and arms are lines, not fills"
    assert len(np.unique(np.round(inked, 3))) > 32, "every patch gets its own frames"
    h, w = d.shape[1:]
    centres = d[:, h // 2, [w // 4, 3 * w // 4]]
    # the eyes are inside the rims: at most the lens tint (8 %) of the way to white
    assert np.all(centres <= 0.08 * 0.95 + 1e-5)
    half = draw_frames(tf_mod, _eye_patches(400), 0.5).numpy()
    framed = (np.abs(half - _eye_patches(400).numpy()).max(axis=(1, 2, 3)) > 0.02).mean()
    assert 0.4 < framed < 0.6


def test_frames_change_the_input_not_the_reconstruction_target():
    x = _eye_patches()
    noisy, target = _run(_plain(frames_prob=1.0), x, seed=7)
    np.testing.assert_allclose(target, x.numpy(), atol=1e-6)  # the target has no frames
    assert np.abs(noisy - target).max(axis=(1, 2, 3)).min() > 0.03  # every input has
    # with the appearance changes on, input and target get the same ones: away from the frames
    # (and the lens tint) they agree
    cfg = _plain(colour_gain=0.2, gamma=0.3, blur_prob=0.5, frames_prob=1.0)
    cfg.stage1.brightness, cfg.stage1.contrast = 0.1, 0.1
    noisy, target = _run(cfg, x, seed=7)
    d = np.abs(noisy - target).max(axis=-1)
    assert np.all(np.percentile(d, 10, axis=(1, 2)) < 0.01)
    assert d.max(axis=(1, 2)).min() > 0.03
