"""Stage 1's warm start and embedding distillation (issue #12: a cheaper encoder layout taught by
the shipped one). On toy shards with the tiny config: a teacher is trained, then a student of
another stride layout starts from its weights and is pulled toward its embedding."""

from __future__ import annotations

import json

import numpy as np
import pytest

from webeyetrack.cli import main

from .test_pipeline import TINY
from .toy_shards import write_toy_shards

pytest.importorskip("tensorflow")


@pytest.fixture(scope="module")
def teacher(tmp_path_factory):
    """A tiny model trained for 2 epochs and saved as the export saves it (full model and encoder .h5)."""
    import argparse

    from webeyetrack.training.blazegaze.cli import _config
    from webeyetrack.training.blazegaze.stage1 import load_stage1

    base = tmp_path_factory.mktemp("distill")
    data = write_toy_shards(base / "data")
    sets = ["--set", f"data.dirs=[{data}]", "--set", f"out_dir={base / 'teacher'}"]
    assert main(["train", "--config", str(TINY), *sets, "--stage", "1"]) == 0
    cfg = _config(argparse.Namespace(config=str(TINY), set=[s for s in sets if s != "--set"]))
    models = load_stage1(cfg)
    models.full.save(str(base / "blazegaze.h5"), include_optimizer=False)
    models.encoder.save(str(base / "encoder.h5"), include_optimizer=False)
    return {"base": base, "data": data, "models": models}


STUDENT_STRIDES = [2, 2, 2, 2, 1]


def _student_model_config():
    """The tiny config's model with the student's strides (the layout the teacher did not have)."""
    from webeyetrack.training.blazegaze.config import load_config

    return load_config(TINY, {"model": {"stage_strides": STUDENT_STRIDES}}).model


def _student(teacher, name, *extra):
    base = teacher["base"]
    sets = ["--set", f"data.dirs=[{teacher['data']}]", "--set", f"out_dir={base / name}",
            "--set", f"model.stage_strides={STUDENT_STRIDES}", "--set", "stage1.epochs=1",
            # 6 steps (the tiny config's) left the two students within TensorFlow's run-to-run noise
            # of each other in one CI run; 30 give distillation room to act
            "--set", "stage1.max_steps_per_epoch=30"]
    for e in extra:
        sets += ["--set", e]
    assert main(["train", "--config", str(TINY), *sets, "--stage", "1"]) == 0
    return json.loads((base / name / "stage1" / "summary.json").read_text())


def test_warm_start_loads_the_teachers_layers_into_another_layout(teacher, capsys):
    from webeyetrack.training.blazegaze.model import build_models
    from webeyetrack.training.blazegaze.stage1 import warm_start

    cfg = _student_model_config()
    student = build_models(cfg)
    warm_start(student, str(teacher["base"] / "blazegaze.h5"))
    assert "warm start" in capsys.readouterr().out
    for a, b in zip(student.encoder.get_weights(), teacher["models"].encoder.get_weights(), strict=True):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(student.head.get_weights(), teacher["models"].head.get_weights(), strict=True):
        np.testing.assert_array_equal(a, b)
    # the same weights on another grid: another embedding, which distillation then pulls back
    x = np.random.default_rng(0).uniform(0, 1, (2, 128, 512, 3)).astype(np.float32)
    assert not np.allclose(student.encoder(x), teacher["models"].encoder(x))


def test_distillation_pulls_the_students_embedding_toward_the_teachers(teacher):
    plain = _student(teacher, "plain", f"stage1.init_weights={teacher['base'] / 'blazegaze.h5'}")
    taught = _student(teacher, "taught", f"stage1.init_weights={teacher['base'] / 'blazegaze.h5'}",
                      f"stage1.distill_teacher={teacher['base'] / 'encoder.h5'}", "stage1.beta_distill=5")
    assert plain["history"][0]["val"]["distill"] == 0.0  # no teacher, no term
    d = taught["history"][0]["val"]["distill"]
    assert np.isfinite(d) and d > 0
    # against the teacher, the taught student's embedding is nearer than the untaught one's
    from webeyetrack.training.blazegaze.model import build_models

    cfg = _student_model_config()
    x = np.random.default_rng(1).uniform(0, 1, (8, 128, 512, 3)).astype(np.float32)
    want = np.asarray(teacher["models"].encoder(x))
    gaps = {}
    for name in ("plain", "taught"):
        m = build_models(cfg)
        m.train.load_weights(str(teacher["base"] / name / "stage1" / "best.h5"))
        gaps[name] = float(np.mean((np.asarray(m.encoder(x)) - want) ** 2))
    assert gaps["taught"] < gaps["plain"], gaps


def test_distillation_without_a_teacher_file_is_a_clear_error(teacher, capsys):
    assert main(["train", "--config", str(TINY), "--set", f"data.dirs=[{teacher['data']}]",
                 "--set", f"out_dir={teacher['base'] / 'bad'}", "--set", "stage1.distill_teacher=/no/such.h5",
                 "--set", "stage1.beta_distill=1", "--stage", "1"]) != 0
    assert "distill_teacher" in capsys.readouterr().err
