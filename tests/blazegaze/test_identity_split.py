"""Identity-held-out split (issue #13): config option, split, the run's prepared data, the eval
report's description of the split and the side-by-side table. No training (seconds)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from webeyetrack.training.blazegaze.config import load_config
from webeyetrack.training.blazegaze.data import (
    make_split,
    split_by_identity,
    subject_identity,
    write_shard_dir,
)
from webeyetrack.training.blazegaze.evaluate import compare_splits, describe_split

from .toy_shards import make_arrays


def _two_identity_shards(path, n_subjects=8):
    """Toy shards whose subjects are variations of two identities, alpha and beta (engine ids)."""
    arrays = make_arrays(n_subjects=n_subjects, groups=2, per_group=10, seed=3)
    index = np.array([int(s.rsplit("-v", 1)[1]) for s in arrays["subject"]])
    names = np.where(index % 2 == 0, "alpha", "beta")
    arrays["subject"] = np.array([f"{n}-v{i // 2:03d}" for n, i in zip(names, index, strict=True)], dtype="<U32")
    return write_shard_dir(path, arrays, shard_size=40, generator={"name": "test_identity_split"})


def test_subject_identity_follows_the_pattern():
    assert subject_identity("grace_hopper-v012") == "grace_hopper"
    assert subject_identity("astronaut-v000") == "astronaut"
    assert subject_identity("p07") == "p07"  # a real dataset's participant is its own identity
    assert subject_identity("p07_s2", r"^(p\d+)_s\d+$") == "p07"


@pytest.mark.parametrize("held", ["alpha", "beta"])
def test_identity_split_tests_only_on_the_held_out_identity(held):
    subs = [f"alpha-v{i:03d}" for i in range(10)] + [f"beta-v{i:03d}" for i in range(7)]
    sp = split_by_identity(subs, [held], val_fraction=0.2, seed=0)
    other = "beta" if held == "alpha" else "alpha"
    assert sp["test"] == sorted(s for s in subs if s.startswith(held))
    assert all(s.startswith(other) for s in sp["train"] + sp["val"])
    assert sp["val"] and sp["train"] and set(sp["train"]).isdisjoint(sp["val"])
    assert sorted(sp["train"] + sp["val"] + sp["test"]) == sorted(subs)


def test_identity_split_refuses_unknown_or_all_identities():
    subs = ["alpha-v000", "alpha-v001", "alpha-v002", "beta-v000"]
    with pytest.raises(ValueError, match="no subject"):
        split_by_identity(subs, ["gamma"], 0.2)
    with pytest.raises(ValueError, match="no identity to train"):
        split_by_identity(subs, ["alpha", "beta"], 0.2)


def test_config_option_yaml_and_validation(tmp_path):
    p = tmp_path / "ho.yaml"
    p.write_text("data:\n  holdout_identities: [grace_hopper]\n")
    cfg = load_config(p)
    assert cfg.data.holdout_identities == ["grace_hopper"]
    assert load_config().data.holdout_identities == []  # default: today's person-independent split
    p.write_text("data:\n  holdout_identity: [grace_hopper]\n")  # typo: unknown keys fail
    with pytest.raises(ValueError, match="unknown option 'holdout_identity'"):
        load_config(p)
    with pytest.raises(ValueError, match="expected list"):
        load_config(overrides={"data": {"holdout_identities": "grace_hopper"}})
    with pytest.raises(ValueError, match="distinct"):
        load_config(overrides={"data": {"holdout_identities": ["a", "a"]}})
    with pytest.raises(ValueError, match="group"):
        load_config(overrides={"data": {"identity_pattern": "^.+-v"}})


def test_prepared_run_holds_out_whole_identities_both_ways(tmp_path):
    from webeyetrack.training.blazegaze.stage1 import Prepared

    data = _two_identity_shards(tmp_path / "shards")
    base = {"data": {"dirs": [str(data)], "val_fraction": 0.25}, "out_dir": str(tmp_path / "run")}
    by_subject = Prepared(load_config(overrides=base))
    both = describe_split(by_subject.split, by_subject.cfg)
    assert both["kind"] == "subject" and both["identities"]["train"] == ["alpha", "beta"]
    for held, other in (("alpha", "beta"), ("beta", "alpha")):
        cfg = load_config(overrides={**base, "data": {**base["data"], "holdout_identities": [held]}})
        prep = Prepared(cfg)
        subj = prep.ds.frames["subject"]
        assert {subject_identity(s) for s in subj[prep.idx["test"]]} == {held}
        assert {subject_identity(s) for s in subj[np.concatenate([prep.idx["train"], prep.idx["val"]])]} == {other}
        assert len(prep.idx["test"]) == int(np.sum(np.char.startswith(subj.astype(str), held)))
        d = describe_split(prep.split, cfg)
        assert d["kind"] == "identity" and d["holdout_identities"] == [held]
        assert d["identities"]["test"] == [held] and d["test_identities_seen_in_training"] == []
        assert make_split(prep.ds.subjects, cfg.data) == prep.split  # deterministic


def _fake_results(split_desc, offset):
    ks = [0, 1, 3, 5, 9]
    mean = {m: {str(k): {"cm": offset + k / 10, "deg": (offset + k / 10) / 1.1} for k in ks}
            for m in ("blazegaze", "blazegaze_corrected", "webgazer", "geometry_ridge")}
    return {"ks": ks, "subjects": ["a", "b"], "mean": mean, "protocol": {"subject_split": split_desc}}


def test_compare_table_puts_the_splits_side_by_side(tmp_path):
    from webeyetrack.cli import main

    subj = {"identities": {"test": ["alpha", "beta"]}, "test_identities_seen_in_training": ["alpha", "beta"]}
    ident = {"identities": {"test": ["beta"]}, "test_identities_seen_in_training": []}
    table = compare_splits({"subject split": _fake_results(subj, 5.0), "beta held out": _fake_results(ident, 7.0)})
    rows = [r for r in table.splitlines() if r.startswith("| subject split") or r.startswith("| beta held out")]
    assert len(rows) == 8
    assert "| beta held out | beta (none) | 2 | blazegaze | 7.00 (6.36) | 7.10 (6.45) |" in table
    assert "alpha, beta (alpha, beta)" in table
    paths = []
    for name, res in (("s", _fake_results(subj, 5.0)), ("i", _fake_results(ident, 7.0))):
        p = tmp_path / f"{name}.json"
        p.write_text(json.dumps(res))
        paths.append(f"{name}={p}")
    assert main(["eval-compare", *paths, "--out", str(tmp_path / "cmp.md")]) == 0
    assert "| i | beta (none) | 2 | webgazer |" in (tmp_path / "cmp.md").read_text()
