"""End to end on tiny toy shards: `webeyetrack train` (stage 1 + MAML) -> `eval` -> `export`."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest
from webeyetrack.training.blazegaze.cli import _config

from webeyetrack.cli import main

from .toy_shards import write_toy_shards

ROOT = Path(__file__).resolve().parents[2]
TINY = ROOT / "training" / "configs" / "tiny.yaml"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    base = tmp_path_factory.mktemp("bg")
    data = write_toy_shards(base / "data")
    out = base / "run"
    sets = ["--set", f"data.dirs=[{data}]", "--set", f"out_dir={out}", "--set", f"export.out_dir={base / 'tfjs'}"]
    assert main(["train", "--config", str(TINY), *sets]) == 0
    assert main(["eval", "--config", str(TINY), *sets]) == 0
    assert main(["export", "--config", str(TINY), *sets]) == 0
    return {"base": base, "out": out, "sets": sets, "tfjs": base / "tfjs"}


def test_train_writes_checkpoints_logs_and_resumes(run, capsys):
    out = run["out"]
    s1 = json.loads((out / "stage1" / "summary.json").read_text())
    assert [h["epoch"] for h in s1["history"]] == [1, 2]
    assert all(np.isfinite(h["train"]["loss"]) for h in s1["history"])
    assert (out / "stage1" / "best.h5").exists() and list((out / "stage1" / "ckpt").glob("ckpt-*"))
    assert list((out / "tb" / "stage1").glob("events.*"))
    assert set(s1["data"]["subjects"]["test"]).isdisjoint(s1["data"]["subjects"]["train"])
    # resuming continues from epoch 2 instead of starting over
    assert main(["train", "--config", str(TINY), *run["sets"], "--stage", "1", "--set", "stage1.epochs=3"]) == 0
    assert "resumed" in capsys.readouterr().out
    s1b = json.loads((out / "stage1" / "summary.json").read_text())
    assert [h["epoch"] for h in s1b["history"]] == [1, 2, 3]


def test_stage2_compares_support_modes_and_inner_rates(run):
    s2 = json.loads((run["out"] / "stage2" / "summary.json").read_text())
    combos = {(r["support_mode"], r["inner_lr"]) for r in s2["runs"]}
    assert combos == {("pose_group", 1e-5), ("pose_group", 0.01), ("random", 1e-5), ("random", 0.01)}
    assert s2["chosen"]["support_mode"] == "pose_group" and s2["chosen"]["inner_lr"] in (1e-5, 0.01)
    for r in s2["runs"]:
        assert np.isfinite(r["val_pose_group"]["after"]) and np.isfinite(r["val_random"]["after"])
    # a 1e-5 inner rate on the head does (almost) nothing: the measurement the sweep is there for
    tiny = [r for r in s2["runs"] if r["inner_lr"] == 1e-5][0]["stage1_head_val_pose_group"]
    assert abs(tiny["after"] - tiny["before"]) < 1e-3


def test_eval_reports_all_methods_on_same_frames(run):
    ev = run["out"] / "eval"
    res = json.loads((ev / "results.json").read_text())
    assert res["ks"] == [0, 1, 3, 5, 9]
    # the report says how subjects were split (today's person-independent split by default)
    sp = res["protocol"]["subject_split"]
    assert sp["kind"] == "subject" and sp["holdout_identities"] == [] and sp["identities"]["test"] == ["toy"]
    assert set(res["methods"]) == {"blazegaze", "blazegaze_corrected", "blazegaze_stage1_head", "webgazer",
                                   "geometry_ridge", "oracle_offset"}
    for m in res["methods"]:
        for k in res["ks"]:
            v = res["mean"][m][str(k)]
            assert np.isfinite(v["cm"]) and v["cm"] > 0 and 0 < v["deg"] < 90
    # k=1 WebGazer (ridge with intercept on one sample) answers the calibration target everywhere,
    # k=0 the screen centre: different numbers on the same query frames
    assert res["mean"]["webgazer"]["0"]["cm"] != res["mean"]["webgazer"]["1"]["cm"]
    assert (ev / "errors_vs_k.png").stat().st_size > 10_000
    assert "| blazegaze |" in (ev / "table.md").read_text()
    assert len((ev / "per_subject.csv").read_text().splitlines()) == 1 + len(res["subjects"]) * 6 * 5
    # the output correction only acts once there are calibration samples
    assert res["mean"]["blazegaze_corrected"]["0"] == res["mean"]["blazegaze"]["0"]
    assert res["mean"]["blazegaze_corrected"]["9"] != res["mean"]["blazegaze"]["9"]
    # the ceiling of a per-person constant correction: no k-dependence. Subtracting the mean
    # residual minimises the SQUARED error, so the mean distance may end a hair above k = 0 on an
    # untrained model; the triangle inequality bounds it by twice the k = 0 error.
    c = res["error_components"]
    assert c["total"] ** 2 == pytest.approx(c["subject"] ** 2 + c["pose_group"] ** 2 + c["frame"] ** 2, rel=1e-6)
    assert "per head-pose cluster" in (ev / "table.md").read_text()
    o = res["mean"]["oracle_offset"]
    assert len({round(o[str(k)]["cm"], 9) for k in res["ks"]}) == 1
    assert o["0"]["cm"] <= 2 * res["mean"]["blazegaze"]["0"]["cm"] + 1e-6


def test_export_writes_tfjs_models_and_card(run):
    out = run["tfjs"]
    for sub in ("", "encoder", "head"):
        mj = json.loads((out / sub / "model.json").read_text())
        assert mj["format"] == "layers-model"
        assert "Lambda" not in json.dumps(mj["modelTopology"])
        for g in mj["weightsManifest"]:
            assert all((out / sub / p).exists() for p in g["paths"])
    card = json.loads((out / "model_card.json").read_text(),
                      parse_constant=lambda c: pytest.fail(f"model_card.json holds {c}: not JSON for the browser"))
    a = card["adaptation"]
    s2 = json.loads((run["out"] / "stage2" / "summary.json").read_text())
    assert a["optimizer"] == "sgd" and a["learning_rate"] == s2["chosen"]["inner_lr"]
    assert a["steps"] == 3 and a["adapt_layers"] == ["head_dense_1", "head_dense_2", "head_out"]
    assert "uint8 / 255" in a["input_normalisation"]["patch"]
    assert a["output_correction"]["gain_ridge"] == 0.003 and a["output_correction"]["offset_ridge"] == 0.0  # config defaults
    assert card["embedding_dim"] == 4 * 16 * 8
    assert card["evaluation"]["pose_group"]["mean"]["blazegaze"]["9"]["cm"] > 0
    assert card["training"]["data"]["frames"]["train"] > 0
    assert (out / "keras" / "blazegaze.h5").exists()
    # the ONNX twin of the encoder (onnxruntime-web path), named in the card
    assert card["files"]["encoder_onnx"] == "encoder/model.onnx" and (out / "encoder" / "model.onnx").stat().st_size > 0


def test_the_readouts_variance_floor_comes_from_validation_pose_groups(run):
    """The floor written in the card with the embedding readout: half the median variance of the
    validation subjects' still-head windows, from stage 2's cached embeddings, recomputed here."""
    from webeyetrack.training.blazegaze.maml import embedding_variance_floor, run_embedding_floor
    from webeyetrack.training.blazegaze.stage1 import Prepared

    cfg = _config(argparse.Namespace(config=str(TINY), set=[s for s in run["sets"] if s != "--set"]))
    prep = Prepared(cfg)
    got = run_embedding_floor(cfg, prep)
    emb = np.load(run["out"] / "stage2" / "embeddings.npy")
    f = prep.ds.frames
    want = []
    for subj in np.unique(f["subject"][prep.idx["val"]]):
        ids = prep.idx["val"][f["subject"][prep.idx["val"]] == subj]
        for g in np.unique(f["pose_group"][ids]):
            x = emb[ids[f["pose_group"][ids] == g]].astype(np.float64)
            if len(x) >= cfg.maml.support_size:
                want.append(np.mean((x - x.mean(axis=0)) ** 2))
    assert got["pose_groups"] == len(want) > 0
    assert got["floor"] == pytest.approx(0.5 * np.median(want), rel=1e-9) and got["floor"] > 0
    with pytest.raises(ValueError, match="no pose group"):
        embedding_variance_floor(emb, {"s": (np.arange(3), np.zeros(3))}, 9, 0.5)


def _config_on_copy(run, tmp_path, subdirs, *sets):
    """The tiny run's config with ``sets`` added, on a copy of its ``subdirs`` (tmp_path / "run")."""
    import shutil

    copy = tmp_path / "run"
    for sub in subdirs:
        shutil.copytree(run["out"] / sub, copy / sub)
    base = [s for s in run["sets"] if s != "--set" and not s.startswith("out_dir=")]
    return _config(argparse.Namespace(config=str(TINY), set=[*base, f"out_dir={copy}", *sets]))


def test_eval_applies_the_readout_when_the_config_has_one(run, tmp_path):
    """With ``maml.correction_embedding_ridge`` the corrected method is the card's whole correction:
    from k = 3 its numbers differ from the gain and offset alone (on a copy of the run)."""
    from webeyetrack.training.blazegaze.evaluate import run_eval

    base = json.loads((run["out"] / "eval" / "results.json").read_text())["mean"]["blazegaze_corrected"]
    cfg = _config_on_copy(run, tmp_path, ("stage1", "stage2"), "maml.correction_embedding_ridge=8")
    got = run_eval(cfg)["mean"]["blazegaze_corrected"]
    assert got["0"] == base["0"]  # no calibration, no correction
    assert got["9"]["cm"] != base["9"]["cm"] and np.isfinite(got["9"]["cm"])


def test_export_writes_the_readouts_pose_subspace_from_validation_pose_groups(run, tmp_path):
    """With ``maml.correction_embedding_pose_weight`` the card carries the head-movement subspace
    (orthonormal rows, variances sorted, from the validation subjects' pose groups) and both the
    card check and the Python tracker's model accept it; on a copy of the run."""
    from webeyetrack.training.blazegaze.export import export_run
    from webeyetrack.training.blazegaze.maml import embedding_pose_subspace, run_embedding_pose_subspace

    from webeyetrack.tracker.correction import card_correction_options
    from webeyetrack.tracker.gaze_model import GazeModel

    cfg = _config_on_copy(run, tmp_path, ("stage1", "stage2", "eval"), "maml.correction_embedding_ridge=8",
                          "maml.correction_embedding_pose_weight=4", "maml.correction_embedding_pose_rank=3")
    sub = run_embedding_pose_subspace(cfg)
    u, v = np.asarray(sub["basis"]), np.asarray(sub["variances"])
    assert u.shape[0] == 3 and len(v) == 3
    np.testing.assert_allclose(u @ u.T, np.eye(3), atol=1e-9)
    assert np.all(np.diff(v) <= 0) and v[0] > 0 and 0 < sub["variance_share"] <= 1
    out = export_run(cfg, out_dir=tmp_path / "tfjs")
    card = json.loads((out / "model_card.json").read_text())
    oc = card["adaptation"]["output_correction"]
    assert oc["embedding_pose_weight"] == 4.0 and len(oc["embedding_pose_subspace"]["variances"]) == 3
    assert u.shape[1] == card["embedding_dim"]
    opts = card_correction_options(card)
    assert opts["embedding_pose_weight"] == 4.0 and opts["embedding_pose_subspace"].dim == u.shape[1]
    assert GazeModel(out).correction_options["embedding_pose_weight"] == 4.0
    with pytest.raises(ValueError, match="two pose clusters"):
        embedding_pose_subspace(np.zeros((4, 3)), np.array(["a"] * 4), np.zeros(4, int), np.zeros((4, 2)), 2)


def test_export_measures_the_response_map_on_validation_subjects(run, tmp_path):
    """With ``maml.correction_response_map`` the card carries the head's mean response on the
    validation subjects (increasing knots, as ``response_knots`` gives on the same answers), the
    card check and the Python tracker's model accept it; on a copy of the run."""
    from webeyetrack.training.blazegaze.export import export_run
    from webeyetrack.training.blazegaze.maml import run_response_map

    from webeyetrack.tracker.correction import ResponseMap
    from webeyetrack.tracker.gaze_model import GazeModel

    cfg = _config_on_copy(run, tmp_path, ("stage1", "stage2", "eval"), "maml.correction_response_map=true",
                          "maml.correction_response_min_frames=3")
    copy = tmp_path / "run"
    out = export_run(cfg, out_dir=tmp_path / "tfjs")
    oc = json.loads((out / "model_card.json").read_text())["adaptation"]["output_correction"]
    rmap = ResponseMap.from_dict(oc["response_map"])
    assert all(len(rmap.pred[a]) >= 2 for a in (0, 1)) and oc["response_map_source"]["frames"] > 0
    assert "response_map" in oc["method"]
    assert GazeModel(out).correction_options["response_map"] == rmap
    from webeyetrack.training.blazegaze.stage1 import load_stage1

    models = load_stage1(cfg)
    models.head.load_weights(str(copy / "stage2" / "head.h5"))
    assert run_response_map(cfg, models)["knots"]["x"]["pred"] == oc["response_map"]["x"]["pred"]


def test_adaptation_matches_hand_written_sgd(run):
    """HeadMAML.adapt_weights == plain NumPy backprop of the card's loss (the browser's procedure)."""
    from webeyetrack.training.blazegaze.config import load_config
    from webeyetrack.training.blazegaze.maml import HeadMAML
    from webeyetrack.training.blazegaze.model import build_models, head_forward_np

    cfg = load_config(TINY)
    models = build_models(cfg.model)
    maml = HeadMAML(models, cfg)
    rng = np.random.default_rng(3)
    x = rng.normal(size=(9, models.embedding_dim + 12)).astype(np.float32)
    g = rng.uniform(-0.4, 0.4, (9, 2)).astype(np.float32)
    ws = [w.astype(np.float64) for w in maml.get()]
    lr, steps = 0.05, 4
    for _ in range(steps):  # manual backprop of mean_i sum (pred - g)^2 through relu MLP
        h0 = x.astype(np.float64)
        a1 = h0 @ ws[0] + ws[1]
        h1 = np.maximum(a1, 0)
        a2 = h1 @ ws[2] + ws[3]
        h2 = np.maximum(a2, 0)
        out = h2 @ ws[4] + ws[5]
        d = 2 * (out - g) / len(x)
        gW3, gb3 = h2.T @ d, d.sum(0)
        d2 = (d @ ws[4].T) * (a2 > 0)
        gW2, gb2 = h1.T @ d2, d2.sum(0)
        d1 = (d2 @ ws[2].T) * (a1 > 0)
        gW1, gb1 = h0.T @ d1, d1.sum(0)
        ws = [w - lr * gr for w, gr in zip(ws, [gW1, gb1, gW2, gb2, gW3, gb3], strict=True)]
    got = maml.adapt_weights(x, g, lr, steps)
    for a, b in zip(got, ws, strict=True):
        np.testing.assert_allclose(a, b, atol=1e-5)
    np.testing.assert_allclose(maml.predict(got, x), head_forward_np(got, x[:, :-12], x[:, -12:]), atol=1e-5)


def test_default_model_meets_size_budget():
    from webeyetrack.training.blazegaze.config import ModelConfig
    from webeyetrack.training.blazegaze.model import build_models

    m = build_models(ModelConfig())
    assert m.embedding_dim == 512
    assert m.inference_param_count() <= 200_000
    assert m.inference_param_count() * 4 <= 700_000
    assert m.full.output_shape == (None, 2)
    assert not any(type(layer).__name__ == "Lambda" for layer in m.train.layers)


def test_train_with_missing_shards_is_a_clear_error(tmp_path, capsys):
    assert main(["train", "--config", str(TINY), "--set", f"data.dirs=[{tmp_path}]"]) == 2
    assert "no manifest.json" in capsys.readouterr().err


def test_model_card_is_strict_json_when_a_sweep_rate_diverged():
    """A MAML sweep rate that diverges records NaN losses; the card must still be JSON that a
    browser's JSON.parse reads (NaN -> null)."""
    import math

    from webeyetrack.training.blazegaze.export import _finite

    card = {"sweep": [{"inner_lr": 0.3, "val": {"before": float("nan"), "after": math.inf}, "steps": 5}],
            "ok": 0.12, "name": "x"}
    clean = _finite(card)
    assert clean == {"sweep": [{"inner_lr": 0.3, "val": {"before": None, "after": None}, "steps": 5}],
                     "ok": 0.12, "name": "x"}
    json.dumps(clean, allow_nan=False)  # raises on any NaN left
