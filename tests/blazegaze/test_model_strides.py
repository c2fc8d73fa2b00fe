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
