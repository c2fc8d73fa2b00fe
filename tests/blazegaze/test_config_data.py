"""Config loading, contract-(2) shards, subject splits, sample weights, baselines (no TensorFlow)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from webeyetrack.training.blazegaze.baselines import (
    GeometryRidge,
    WebGazerRidge,
    ridge_fit,
    webgazer_features,
)
from webeyetrack.training.blazegaze.config import load_config
from webeyetrack.training.blazegaze.data import (
    ShardDataset,
    ShardFormatError,
    screen_size_cm,
    split_subjects,
    write_shard_dir,
)
from webeyetrack.training.blazegaze.losses import grid_weights, lookup_weights

from .toy_shards import SCREEN_CM, make_arrays


def test_yaml_overrides_defaults_and_rejects_typos(tmp_path):
    p = tmp_path / "exp.yaml"
    p.write_text("stage1:\n  epochs: 3\nmaml:\n  inner_lr: 1\n")
    cfg = load_config(p)
    assert cfg.stage1.epochs == 3 and cfg.stage1.batch_size == 8  # paper default kept
    assert cfg.maml.inner_lr == 1.0 and isinstance(cfg.maml.inner_lr, float)
    assert cfg.maml.support_size == 9 and cfg.maml.query_size == 100
    p.write_text("stage1:\n  epoch: 3\n")
    with pytest.raises(ValueError, match="unknown option 'epoch'"):
        load_config(p)
    p.write_text("stage1:\n  epochs: many\n")
    with pytest.raises(ValueError, match="expected int"):
        load_config(p)
    with pytest.raises(ValueError, match="support_mode"):
        load_config(None, {"maml": {"support_mode": "bogus"}})


def test_shards_round_trip_and_stream_by_shard(tmp_path):
    arrays = make_arrays(n_subjects=3, groups=2, per_group=5)
    write_shard_dir(tmp_path / "d", arrays, shard_size=7)
    man = json.loads((tmp_path / "d" / "manifest.json").read_text())
    assert man["format"] == "webeyetrack-shards/1" and man["num_samples"] == 30 and len(man["shards"]) == 5
    ds = ShardDataset([tmp_path / "d"])
    assert len(ds) == 30 and ds.subjects == ["toy-v000", "toy-v001", "toy-v002"]
    idx = np.array([29, 0, 13, 8])
    np.testing.assert_array_equal(ds.patches(idx), arrays["patch"][idx])
    np.testing.assert_allclose(ds.frames["target_norm"], arrays["target_norm"])
    chunks = list(ds.iter_shard_chunks(np.arange(30), np.random.default_rng(0)))
    assert sorted(np.concatenate(chunks).tolist()) == list(range(30))
    assert all(len(set(ds.frames.shard_file[c].tolist())) == 1 for c in chunks)
    np.testing.assert_allclose(screen_size_cm(ds.frames), SCREEN_CM, rtol=1e-4)


def test_bad_shards_fail_clearly(tmp_path):
    arrays = make_arrays(n_subjects=1, groups=1, per_group=3)
    bad = dict(arrays)
    bad["head_R"] = bad["head_R"].astype(np.float64)
    with pytest.raises(ShardFormatError, match="head_R has dtype float64"):
        write_shard_dir(tmp_path / "x", bad)
    bad = {k: v for k, v in arrays.items() if k != "pose_group"}
    with pytest.raises(ShardFormatError, match="missing fields"):
        write_shard_dir(tmp_path / "x", bad)
    with pytest.raises(ShardFormatError, match="no manifest.json"):
        ShardDataset([tmp_path / "nothing"])
    write_shard_dir(tmp_path / "y", arrays)
    m = json.loads((tmp_path / "y" / "manifest.json").read_text())
    m["format"] = "other/1"
    (tmp_path / "y" / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(ShardFormatError, match="format"):
        ShardDataset([tmp_path / "y"])


def test_subject_split_is_person_independent_and_stable():
    subs = [f"s{i:02d}" for i in range(20)]
    a = split_subjects(subs, 0.15, 0.15, seed=0)
    assert set(a["train"]) | set(a["val"]) | set(a["test"]) == set(subs)
    assert not (set(a["train"]) & set(a["test"])) and not (set(a["val"]) & set(a["test"]))
    assert len(a["test"]) == 3 and len(a["val"]) == 3
    assert split_subjects(list(reversed(subs)), 0.15, 0.15, seed=0) == a
    b = split_subjects(subs + ["s99"], 0.15, 0.15, seed=0)
    moved = [s for s in a["test"] if s not in b["test"]]
    assert len(moved) <= 1  # adding a subject does not reshuffle the split
    assert split_subjects(subs, 0.15, 0.15, seed=1) != a
    assert len(split_subjects(["a", "b", "c"], 0.1, 0.1)["test"]) == 1
    with pytest.raises(ValueError, match="too few"):
        split_subjects(["a", "b"], 0.5, 0.5)


def test_inverse_frequency_weights_balance_the_grid():
    rng = np.random.default_rng(0)
    t = np.concatenate([rng.uniform(-0.5, 0.0, (900, 2)), rng.uniform(0.0, 0.5, (100, 2))])
    w, table = grid_weights(t, 2, clip=100)  # 2x2 grid: the two occupied cells are the quadrants
    np.testing.assert_allclose(w[:900], 1000 / (2 * 900), rtol=1e-6)
    np.testing.assert_allclose(w[900:], 1000 / (2 * 100), rtol=1e-6)
    assert abs(w.mean() - 1) < 1e-5 and abs(w[900:].sum() / w[:900].sum() - 1) < 1e-5
    np.testing.assert_allclose(lookup_weights(table, t), w)
    w30, table30 = grid_weights(t, 30, clip=100)
    assert table30.shape == (30, 30) and abs(w30.mean() - 1) < 1e-5
    assert grid_weights(t, 30, clip=2.0)[0].max() <= 2.0


def test_ridge_and_baseline_features():
    rng = np.random.default_rng(1)
    X = rng.normal(size=(50, 5))
    W = rng.normal(size=(5, 2))
    Y = X @ W + 0.3
    Wf, b = ridge_fit(X, Y, 1e-8)
    np.testing.assert_allclose(Wf, W, atol=1e-5)
    np.testing.assert_allclose(b, 0.3, atol=1e-5)
    # underdetermined (k < features): interpolates the calibration samples
    Wf, b = ridge_fit(X[:3], Y[:3], 1e-8)
    np.testing.assert_allclose(X[:3] @ Wf + b, Y[:3], atol=1e-4)
    arr = make_arrays(n_subjects=1, groups=1, per_group=4)
    f = webgazer_features(arr["patch"])
    assert f.shape == (4, 120) and f.min() >= 0 and f.max() == 255  # equalised: full range
    wg = WebGazerRidge(1e-5)
    assert np.all(wg.predict(f) == 0)  # no calibration: screen centre
    wg.fit(f[:1], arr["target_norm"][:1])
    np.testing.assert_allclose(wg.predict(f[:1]), arr["target_norm"][:1], atol=1e-5)
    g = GeometryRidge.population(X, Y, 1e-6)
    np.testing.assert_allclose(g.predict(X), Y, atol=1e-3)
    with pytest.raises(ValueError, match="uint8"):
        webgazer_features(arr["patch"].astype(np.float32))


def test_calibration_pick_uses_one_still_pose_and_tests_on_the_others():
    from webeyetrack.training.blazegaze.evaluate import GRID_STEP, pick_calibration

    rng = np.random.default_rng(0)
    ids = np.arange(100, 140)
    groups = np.repeat([0, 1, 2, 3], 10)
    targets = np.zeros((200, 2), np.float32)
    targets[ids] = rng.uniform(-0.5, 0.5, (40, 2))
    cal, qry = pick_calibration(ids, groups, targets, 9, "pose_group", rng)
    g = groups[np.searchsorted(ids, cal)]
    assert len(set(cal.tolist())) == 9 and len(set(g.tolist())) == 1
    assert set(groups[np.searchsorted(ids, qry)].tolist()) == {0, 1, 2, 3} - {int(g[0])}
    # first calibration sample is the frame nearest the screen centre within that pose group
    pool = ids[groups == g[0]]
    assert cal[0] == pool[np.argmin(np.linalg.norm(targets[pool], axis=1))]
    rest = pool[pool != cal[0]]
    assert cal[1] == rest[np.argmin(np.linalg.norm(targets[rest] - [-GRID_STEP, -GRID_STEP], axis=1))]  # top-left dot
    cal_r, qry_r = pick_calibration(ids, groups, targets, 9, "random", rng)
    assert not set(cal_r.tolist()) & set(qry_r.tolist()) and len(cal_r) + len(qry_r) == 40
    with pytest.raises(ValueError, match="no pose group"):
        pick_calibration(ids, groups, targets, 11, "pose_group", rng)


def test_error_components_recover_known_person_pose_and_frame_parts():
    from webeyetrack.training.blazegaze.evaluate import error_components

    rng = np.random.default_rng(3)
    subj, group, parts = [], [], {"subject": [], "pose_group": [], "frame": []}
    for s in range(4):
        off_s = rng.normal(0, 2.0, 2)
        for g in range(5):
            off_g = rng.normal(0, 1.0, 2)
            noise = rng.normal(0, 0.5, (12, 2))
            noise -= noise.mean(axis=0)  # exactly zero-mean within the group
            subj += [f"p{s}"] * 12
            group += [g] * 12
            parts["subject"].append(np.tile(off_s, (12, 1)))
            parts["pose_group"].append(np.tile(off_g, (12, 1)))
            parts["frame"].append(noise)
    P = {k: np.concatenate(v) for k, v in parts.items()}
    # make each subject's pose offsets sum to zero so the parts are exactly the nested means
    for s in range(4):
        m = np.array(subj) == f"p{s}"
        P["pose_group"][m] -= P["pose_group"][m].mean(axis=0)
    res = P["subject"] + P["pose_group"] + P["frame"]
    c = error_components(res, np.array(subj), np.array(group))

    def rms(x):
        return np.sqrt(np.mean(np.sum(x**2, axis=1)))

    for k in ("subject", "pose_group", "frame"):
        assert c[k] == pytest.approx(rms(P[k]), rel=1e-9)
    assert c["total"] ** 2 == pytest.approx(c["subject"] ** 2 + c["pose_group"] ** 2 + c["frame"] ** 2)
    assert c["frames"] == len(res)
    # the same group number in two subjects is two clusters, not one
    assert error_components(np.array([[1.0, 0], [-1, 0], [3, 0], [5, 0]]), np.array(["a", "a", "b", "b"]),
                            np.array([0, 0, 0, 0]))["pose_group"] == 0


def test_stage2_subset_keeps_whole_pose_groups():
    from types import SimpleNamespace

    from webeyetrack.training.blazegaze.maml import stage2_train_indices, subject_frames

    subject = np.repeat(["a", "b"], 50)
    groups = np.repeat(np.arange(10), 10)  # 5 groups of 10 frames per subject
    prep = SimpleNamespace(ds=SimpleNamespace(frames={"subject": subject, "pose_group": groups}),
                           idx={"train": np.arange(100)}, cfg=SimpleNamespace(maml=SimpleNamespace(support_size=9)))
    np.testing.assert_array_equal(stage2_train_indices(prep, 0, 0), np.arange(100))
    sub = stage2_train_indices(prep, 2, 0)
    assert len(sub) == 40
    for s in ("a", "b"):
        g = groups[sub[subject[sub] == s]]
        assert len(np.unique(g)) == 2 and all((g == x).sum() == 10 for x in np.unique(g))  # whole groups
    frames = subject_frames(prep, "train", sub)
    assert sorted(frames) == ["a", "b"] and all(len(v[0]) == 20 for v in frames.values())


def test_stage2_choice_breaks_ties_toward_the_smaller_inner_rate():
    from webeyetrack.training.blazegaze.maml import choose_run

    def run(mode, lr, pg, rnd):
        return {"support_mode": mode, "inner_lr": lr, "val_pose_group": {"after": pg}, "val_random": {"after": rnd}}

    # the painted run's sweep (docs/training/identity_split/painted_full/): 0.01 lowest by 0.02 %
    painted = [run("pose_group", 1e-5, 0.16020, 0.15939), run("pose_group", 0.001, 0.158525, 0.15730),
               run("pose_group", 0.01, 0.158497, 0.15128), run("random", 0.01, 0.15965, 0.15193)]
    assert choose_run(painted, "best", 0.0)["inner_lr"] == 0.01
    assert choose_run(painted, "best", 0.005)["inner_lr"] == 0.001
    # the shipped model's sweep: 1e-5 is 0.9 % worse, not tied, so 0.001 stays
    shipped = [run("pose_group", 1e-5, 0.12700, 0.130), run("pose_group", 0.001, 0.12591, 0.128),
               run("random", 0.001, 0.12837, 0.1284)]
    best = choose_run(shipped, "best", 0.005)
    assert (best["support_mode"], best["inner_lr"]) == ("pose_group", 0.001)
    # "random" judges by the random-split error and only among random runs
    assert choose_run(painted, "random", 0.005)["support_mode"] == "random"
    with pytest.raises(ValueError, match="no run"):
        choose_run(shipped[:2], "random")
