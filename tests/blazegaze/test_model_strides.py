"""Encoder strides (issue #12): the cheaper layout keeps the model's interface (128x512 patch,
512-d embedding, full-size reconstruction) and costs about a quarter of the paper layout's
multiply-adds; inconsistent strides are refused with a clear message."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from webeyetrack.training.blazegaze.config import ModelConfig

pytest.importorskip("tensorflow")


def _macs(models) -> int:
    """Multiply-adds of the encoder's conv layers (from their output shapes and kernels)."""
    total = 0
    for layer in models.encoder.layers:
        kind = type(layer).__name__
        if kind not in ("Conv2D", "DepthwiseConv2D"):
            continue
        _, h, w, c_out = layer.output.shape
        kh, kw = layer.kernel_size
        c_in = int(layer.input.shape[-1])
        total += h * w * kh * kw * (c_in if kind == "DepthwiseConv2D" else c_in * c_out)
    return int(total)


def test_fast_layout_keeps_the_interface_and_quarters_the_cost():
    from webeyetrack.training.blazegaze.model import build_models

    paper = build_models(ModelConfig())
    fast = build_models(ModelConfig(stem_stride=4, stem_kernel=4, stage_strides=[1, 2, 2, 2, 1]))
    for m in (paper, fast):
        assert m.embedding_dim == 512
        assert tuple(m.train.outputs[1].shape[1:]) == (128, 512, 3)
        x = np.zeros((1, 128, 512, 3), np.float32)
        assert m.encoder(x).shape == (1, 512)
    ratio = _macs(fast) / _macs(paper)
    assert 0.2 < ratio < 0.35, ratio
    # same layers, other strides; the 4x4 stem has 7 x 3 x 24 more weights than the 3x3 one
    assert fast.inference_param_count() - paper.inference_param_count() == 7 * 3 * 24


def test_early_stage_strides_halve_the_fast_layout_again():
    """Stage 0 at stride 2 (trained and measured in the fourteenth session, not shipped:
    docs/training/fast_layout/stage0_stride2/): the 4x4 stem stays at full resolution, stages 0-2
    each halve the grid and stages 3-4 run on the 4x16 grid; as many weights, about half of the
    fast layout's multiply-adds."""
    from webeyetrack.training.blazegaze.model import build_models

    fast = build_models(ModelConfig(stem_stride=4, stem_kernel=4, stage_strides=[1, 2, 2, 2, 1]))
    early = build_models(ModelConfig(stem_stride=4, stem_kernel=4, stage_strides=[2, 2, 2, 1, 1]))
    assert early.embedding_dim == 512
    assert tuple(early.train.outputs[1].shape[1:]) == (128, 512, 3)
    assert early.encoder(np.zeros((1, 128, 512, 3), np.float32)).shape == (1, 512)
    assert early.inference_param_count() == fast.inference_param_count()
    ratio = _macs(early) / _macs(fast)
    assert 0.4 < ratio < 0.55, ratio


def test_inconsistent_strides_are_refused():
    from webeyetrack.training.blazegaze.model import build_models

    with pytest.raises(ValueError, match="one stride per stage"):
        build_models(ModelConfig(stage_strides=[1, 2, 2]))
    with pytest.raises(ValueError, match="downsamples by 64"):
        build_models(ModelConfig(stem_stride=4, stem_kernel=4))
    with pytest.raises(ValueError, match="stem_kernel .3. must be at least"):
        build_models(ModelConfig(stem_stride=4, stage_strides=[1, 2, 2, 2, 1]))


CONFIGS = sorted((Path(__file__).resolve().parents[2] / "training" / "configs").glob("*.yaml"))


@pytest.mark.parametrize("path", CONFIGS, ids=[p.name for p in CONFIGS])
def test_every_shipped_config_loads_and_builds(path):
    from webeyetrack.training.blazegaze.config import load_config
    from webeyetrack.training.blazegaze.model import build_models

    assert build_models(load_config(path).model).embedding_dim > 0


FAST = dict(stem_stride=4, stem_kernel=4, stage_strides=[1, 2, 2, 2, 1])


def test_stage_kernels_set_each_stage_and_a_warm_start_crops_the_centre(tmp_path):
    """3x3 depthwise in stage 0 (issue #12: the stage's two 5x5 layers are half the encoder's time
    in TF.js wasm); a model with 5x5 everywhere warm-starts it with the centre of each kernel."""
    from webeyetrack.training.blazegaze.model import build_models
    from webeyetrack.training.blazegaze.stage1 import warm_start

    fast = build_models(ModelConfig(**FAST))
    small = build_models(ModelConfig(**FAST, stage_kernels=[3, 5, 5, 5, 5]))
    kernels = {la.name: la.kernel_size for la in small.encoder.layers if type(la).__name__ == "DepthwiseConv2D"}
    assert kernels["s0b0_dw1"] == kernels["s0b1_dw1"] == (3, 3) and kernels["s1b0_dw1"] == (5, 5)
    assert 0.75 < _macs(small) / _macs(fast) < 0.9
    assert small.encoder(np.zeros((1, 128, 512, 3), np.float32)).shape == (1, 512)

    rng = np.random.default_rng(0)
    fast.train.set_weights([rng.normal(size=w.shape).astype(np.float32) for w in fast.train.get_weights()])
    h5 = tmp_path / "fast.h5"
    fast.train.save_weights(str(h5))
    warm_start(small, str(h5), ModelConfig(**FAST, stage_kernels=[3, 5, 5, 5, 5]))
    src, dst = fast.train.get_layer("s0b1_dw1").get_weights(), small.train.get_layer("s0b1_dw1").get_weights()
    np.testing.assert_array_equal(dst[0], src[0][1:4, 1:4])  # the centre 3x3 of the 5x5
    np.testing.assert_array_equal(dst[1], src[1])  # bias as it was
    for name in ("stem", "s1b0_dw1", "s4b0_pw1", "head_out"):
        for a, b in zip(fast.train.get_layer(name).get_weights(), small.train.get_layer(name).get_weights(), strict=True):
            np.testing.assert_array_equal(a, b)
    # a warm start that is not a crop is refused by name
    wide = build_models(ModelConfig(**FAST, stage_channels=[32, 48, 64, 96, 96]))
    wide.train.save_weights(str(tmp_path / "wide.h5"))
    with pytest.raises(ValueError):
        warm_start(small, str(tmp_path / "wide.h5"), ModelConfig(**FAST, stage_kernels=[3, 5, 5, 5, 5]))


def test_stage_kernels_must_be_odd_and_one_per_stage():
    from webeyetrack.training.blazegaze.config import load_config

    for bad in ([3, 5], [4, 5, 5, 5, 5], [0, 5, 5, 5, 5]):
        with pytest.raises(ValueError, match="stage_kernels"):
            load_config(None, {"model": {"stage_kernels": bad}})
