"""Weight interpolation between two BlazeGaze models (issue #13's halfway candidate): every layer both
files hold is mixed, a layer only one holds is refused unless named, and alpha outside [0, 1] is
refused."""

from __future__ import annotations

import numpy as np
import pytest
from webeyetrack.training.blazegaze.config import ModelConfig

pytest.importorskip("tensorflow")

FAST = ModelConfig(stem_stride=4, stem_kernel=4, stage_strides=[1, 2, 2, 2, 1])


def _random(models, seed):
    rng = np.random.default_rng(seed)
    models.train.set_weights([rng.normal(size=w.shape).astype(np.float32) for w in models.train.get_weights()])


def test_halfway_mixes_shared_layers_and_takes_the_decoder_from_the_file_that_has_it(tmp_path):
    from webeyetrack.training.blazegaze.interpolate import interpolate
    from webeyetrack.training.blazegaze.model import build_models

    a, b = build_models(FAST), build_models(FAST)
    _random(a, 1)
    _random(b, 2)
    a.full.save_weights(str(tmp_path / "a.h5"))  # as exported: no decoder
    b.train.save_weights(str(tmp_path / "b.h5"))  # as stage 1 saves it: with the decoder
    with pytest.raises(ValueError, match="only one of the two files"):
        interpolate(FAST, str(tmp_path / "a.h5"), str(tmp_path / "b.h5"), 0.5, str(tmp_path / "m.h5"))
    info = interpolate(FAST, str(tmp_path / "a.h5"), str(tmp_path / "b.h5"), 0.25, str(tmp_path / "m.h5"),
                       ("dec_", "reconstruction"))
    assert info["mixed_layers"] > 0 and info["taken_layers"] > 0 and info["l2_distance_a_b"] > 0
    m = build_models(FAST)
    m.train.load_weights(str(tmp_path / "m.h5"))
    for name in ("stem", "s2b0_pw1_out", "head_out"):
        for wm, wa, wb in zip(*(x.train.get_layer(name).get_weights() for x in (m, a, b)), strict=True):
            np.testing.assert_allclose(wm, 0.75 * wa + 0.25 * wb, rtol=1e-6, atol=1e-6)
    for wm, wb in zip(m.train.get_layer("reconstruction").get_weights(),
                      b.train.get_layer("reconstruction").get_weights(), strict=True):
        np.testing.assert_array_equal(wm, wb)


def test_bad_alpha_and_missing_files_are_refused(tmp_path):
    from webeyetrack.training.blazegaze.interpolate import interpolate

    with pytest.raises(ValueError, match="alpha"):
        interpolate(FAST, "a.h5", "b.h5", 1.5, str(tmp_path / "m.h5"))
    with pytest.raises(FileNotFoundError):
        interpolate(FAST, str(tmp_path / "none.h5"), str(tmp_path / "none.h5"), 0.5, str(tmp_path / "m.h5"))
