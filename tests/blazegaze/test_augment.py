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
