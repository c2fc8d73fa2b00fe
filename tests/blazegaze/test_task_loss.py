"""Stage 1's calibration tasks and calibrated-task loss (issue #13: the error that is left after one
calibration at one head pose, the one a new face meets once the head moves)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from webeyetrack.cli import main
from webeyetrack.tracker.correction import fit_output_correction

from .test_pipeline import TINY
from .toy_shards import write_toy_shards

pytest.importorskip("tensorflow")


def _tasks(seed, tasks=3, support=9, query=7):
    rng = np.random.default_rng(seed)
    g = rng.uniform(-0.45, 0.45, (tasks, support + query, 2))
    pog = g + rng.normal(0, 0.05, g.shape)
    return pog, g


@pytest.mark.parametrize("ridges", [(0.003, 0.0), (0.5, 0.2)])
def test_the_task_loss_is_the_deployed_correction_fitted_on_the_support(ridges):
    from webeyetrack.training.blazegaze.losses import calibrated_task_loss

    pog, g = _tasks(0)
    want = []
    for p, t in zip(pog, g, strict=True):
        c = fit_output_correction(p[:9], t[:9], *ridges)
        want.append(np.sum((c.apply(p[9:]) - t[9:]) ** 2, axis=1))
    got = float(calibrated_task_loss(pog.reshape(-1, 2).astype(np.float32), g.reshape(-1, 2).astype(np.float32),
                                     3, 9, *ridges))
    assert got == pytest.approx(float(np.mean(want)), rel=1e-4)


def test_with_the_readout_the_task_loss_is_the_deployed_correction_and_readout():
    from webeyetrack.training.blazegaze.losses import calibrated_task_loss

    pog, g = _tasks(3)
    emb = np.random.default_rng(4).normal(0, 0.01, (*pog.shape[:2], 24))
    want = []
    for p, t, e in zip(pog, g, emb, strict=True):
        c = fit_output_correction(p[:9], t[:9], 0.003, 0.0, embedding_ridge=8.0, embeddings=e[:9])
        want.append(np.sum((c.apply(p[9:], embedding=e[9:]) - t[9:]) ** 2, axis=1))
    flat = [a.reshape(len(pog) * pog.shape[1], -1).astype(np.float32) for a in (pog, g, emb)]
    got = float(calibrated_task_loss(flat[0], flat[1], 3, 9, 0.003, 0.0, flat[2], 8.0))
    assert got == pytest.approx(float(np.mean(want)), rel=1e-3)
    # the readout changes the answer (it is not a no-op on these embeddings)
    assert abs(got - float(calibrated_task_loss(flat[0], flat[1], 3, 9, 0.003, 0.0))) > 1e-4


def test_the_task_loss_forgives_what_calibration_fixes_and_not_what_it_cannot():
    from webeyetrack.training.blazegaze.losses import calibrated_task_loss

    _, g = _tasks(1)
    rng = np.random.default_rng(2)
    # a per-task gain and offset (a person's kappa, a face the model reads too small): fixed by calibration
    gain, offset = rng.uniform(0.6, 1.4, (3, 1, 2)), rng.uniform(-0.2, 0.2, (3, 1, 2))
    affine = (g * gain + offset).reshape(-1, 2).astype(np.float32)
    flat = g.reshape(-1, 2).astype(np.float32)
    assert float(calibrated_task_loss(affine, flat, 3, 9, 0.0, 0.0)) < 1e-10
    assert float(np.mean(np.sum((affine - flat) ** 2, axis=1))) > 1e-3
    # an offset that appears only after the support (the head moved): charged in full
    moved = g * gain + offset
    moved[:, 9:] += 0.1
    # calibration read the face's gain, so the shift comes back divided by it
    want = float(np.mean(np.sum((0.1 / gain) ** 2, axis=-1)))
    assert float(calibrated_task_loss(moved.reshape(-1, 2).astype(np.float32), flat, 3, 9, 0.0, 0.0)) == \
        pytest.approx(want, rel=1e-4)


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    base = tmp_path_factory.mktemp("tasks")
    return {"base": base, "data": write_toy_shards(base / "data", n_subjects=8, groups=4, per_group=10)}


def test_task_plan_draws_support_from_one_pose_group_and_query_from_the_others(toy):
    from webeyetrack.training.blazegaze.config import load_config
    from webeyetrack.training.blazegaze.stage1 import Prepared, task_plan

    cfg = load_config(TINY, {"data": {"dirs": [str(toy["data"])]},
                             "stage1": {"batching": "tasks", "task_support": 9, "task_query": 6}})
    prep = Prepared(cfg)
    train = set(prep.idx["train"].tolist())
    f = prep.ds.frames
    plan = task_plan(prep, prep.idx["train"], cfg.stage1, np.random.default_rng(0))
    tasks = [t for _, ts in plan for t in ts]
    assert tasks
    for ids, ts in plan:
        for t in ts:
            assert len(t) == 15 and set(t.tolist()) <= set(ids.tolist()) <= train
            assert len(set(f["subject"][t].tolist())) == 1
            sup, qry = t[:9], t[9:]
            assert len(set(f["pose_group"][sup].tolist())) == 1
            assert f["pose_group"][sup[0]] not in set(f["pose_group"][qry].tolist())
    # every pose group of a subject with another group beside it is a support once
    groups = {(f["subject"][t[0]], f["pose_group"][t[0]]) for t in tasks}
    assert len(groups) == len(tasks)


def test_training_on_tasks_logs_the_calibrated_loss_and_its_weight_acts(toy):
    base = toy["base"]
    hist = {}
    for name, beta in (("control", 0.0), ("task", 5.0)):
        sets = ["--set", f"data.dirs=[{toy['data']}]", "--set", f"out_dir={base / name}",
                "--set", "stage1.batching=tasks", "--set", "stage1.epochs=1", "--set", f"stage1.beta_task={beta}",
                "--set", "stage1.task_query=5"]
        assert main(["train", "--config", str(TINY), *sets, "--stage", "1"]) == 0
        hist[name] = json.loads((base / name / "stage1" / "summary.json").read_text())["history"][0]
    for h in hist.values():
        assert np.isfinite(h["train"]["task"]) and h["train"]["task"] > 0
        assert np.isfinite(h["val"]["task"]) and h["val"]["task"] > 0
    sets = ["--set", f"data.dirs=[{toy['data']}]", "--set", f"out_dir={base / 'readout'}",
            "--set", "stage1.batching=tasks", "--set", "stage1.epochs=1", "--set", "stage1.beta_task=1",
            "--set", "stage1.task_readout=true", "--set", "maml.correction_embedding_ridge=8",
            "--set", "stage1.task_batch=2"]  # two tasks a step: the loss's per-task reshape
    assert main(["train", "--config", str(TINY), *sets, "--stage", "1"]) == 0
    h = json.loads((base / "readout" / "stage1" / "summary.json").read_text())["history"][0]
    assert np.isfinite(h["train"]["task"]) and np.isfinite(h["val"]["task"])
    # the optimised total is the weighted sum of the logged terms, the task term with its weight
    # (an identity of every step, so of the epoch means, whatever path CPU TensorFlow's
    # nondeterministic sums take; comparing the two runs' totals was such a path and flaked)
    from webeyetrack.training.blazegaze.config import load_config

    s1 = load_config(TINY).stage1
    for name, beta in (("control", 0.0), ("task", 5.0)):
        t = hist[name]["train"]
        base_terms = (s1.beta_reconstruction * t["recon"] + s1.beta_gaze * t["gaze"]
                      + s1.beta_consistency * t["consistency"])
        assert t["loss"] == pytest.approx(base_terms + beta * t["task"], rel=1e-3)
    # and the task term is a visible part of the weighted run's total
    assert 5.0 * hist["task"]["train"]["task"] > 0.01 * hist["task"]["train"]["loss"]


def test_the_task_loss_needs_task_batches_and_a_correction(toy, capsys):
    base = toy["base"]
    common = ["--set", f"data.dirs=[{toy['data']}]", "--set", f"out_dir={base / 'bad'}", "--stage", "1"]
    assert main(["train", "--config", str(TINY), *common, "--set", "stage1.beta_task=1"]) != 0
    assert "batching: tasks" in capsys.readouterr().err
    assert main(["train", "--config", str(TINY), *common, "--set", "stage1.batching=minibatch"]) != 0
    assert "stage1.batching" in capsys.readouterr().err
    assert main(["train", "--config", str(TINY), *common, "--set", "stage1.batching=tasks",
                 "--set", "stage1.beta_task=1", "--set", "maml.correction_gain_ridge=null"]) != 0
    assert "correction_gain_ridge" in capsys.readouterr().err
    assert main(["train", "--config", str(TINY), *common, "--set", "stage1.batching=tasks",
                 "--set", "stage1.beta_task=1", "--set", "stage1.task_readout=true"]) != 0
    assert "correction_embedding_ridge" in capsys.readouterr().err
