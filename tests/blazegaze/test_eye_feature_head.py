"""The head input with landmark eye features (model.eye_features) and embedding dropout
(model.embedding_dropout), issue #13: train tiny -> export -> the card says how to build the
18-value input -> the Python tracker's GazeModel builds it and predicts with it."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from webeyetrack.cli import main
from webeyetrack.geometry.frame import EYE_FEATURE_NAMES
from webeyetrack.tracker.gaze_model import GazeModel, ModelError, eye_feature_norm, pose_vector

from .toy_shards import write_toy_shards

ROOT = Path(__file__).resolve().parents[2]
TINY = ROOT / "training" / "configs" / "tiny.yaml"


@pytest.fixture(scope="module")
def export(tmp_path_factory):
    base = tmp_path_factory.mktemp("eyehead")
    data = write_toy_shards(base / "data", eye_features=len(EYE_FEATURE_NAMES), n_subjects=5)
    sets = ["--set", f"data.dirs=[{data}]", "--set", f"out_dir={base / 'run'}", "--set", f"export.out_dir={base / 'tfjs'}",
            "--set", "model.eye_features=true", "--set", "model.embedding_dropout=0.5",
            "--set", "maml.steps=4", "--set", "maml.inner_lr_sweep=[0.01]"]
    assert main(["train", "--config", str(TINY), *sets]) == 0
    assert main(["export", "--config", str(TINY), *sets]) == 0
    return {"base": base, "tfjs": base / "tfjs", "data": data}


def test_card_states_the_eye_feature_normalisation(export):
    card = json.loads((export["tfjs"] / "model_card.json").read_text())
    assert card["inputs"]["head_pose"] == [12 + len(EYE_FEATURE_NAMES)]
    norm = card["adaptation"]["input_normalisation"]["eye_features"]
    assert norm["names"] == list(EYE_FEATURE_NAMES)
    # the statistics of the training frames' features, not placeholders
    from webeyetrack.training.blazegaze.data import ShardDataset

    s1 = json.loads((export["base"] / "run" / "stage1" / "summary.json").read_text())
    train = set(s1["data"]["subjects"]["train"])
    ds = ShardDataset([export["data"]])
    sel = np.isin(ds.frames["subject"], sorted(train))
    eye = ds.frames["eye_features"][sel].astype(np.float64)
    np.testing.assert_allclose(norm["mean"], eye.mean(axis=0), rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(norm["std"], eye.std(axis=0), rtol=1e-5, atol=1e-7)
    assert "eye features" in card["adaptation"]["input_normalisation"]["head_pose"]
    # the exported models carry no dropout layer (stage 1's training graph only)
    layers = json.loads((export["tfjs"] / "head" / "model.json").read_text())["modelTopology"]["model_config"]["config"]["layers"]
    assert not [lay for lay in layers if lay["class_name"] == "Dropout"]


def test_python_tracker_builds_and_uses_the_18_value_input(export):
    model = GazeModel(export["tfjs"])
    mean, std = model.eye_norm
    R, origin = np.eye(3), np.array([1.0, -2.0, 50.0])
    eye = mean + 2 * std
    x = model.head_input(R, origin, eye)
    assert x.shape == (18,)
    np.testing.assert_allclose(x[:12], pose_vector(R, origin, model.pose_scale_cm), rtol=1e-6)
    np.testing.assert_allclose(x[12:], 2.0, rtol=1e-5)
    emb = np.zeros(int(model.card["embedding_dim"]), np.float32)
    a, b = model.predict(emb, x), model.predict(emb, model.head_input(R, origin, mean - 2 * std))
    assert np.all(np.isfinite(a)) and a != b  # the eye features reach the output
    with pytest.raises(ValueError, match="eye features"):
        model.head_input(R, origin, None)


def test_cards_with_a_wrong_eye_feature_section_are_refused():
    base = {"inputs": {"head_pose": [18]},
            "adaptation": {"input_normalisation": {"eye_features": {
                "names": list(EYE_FEATURE_NAMES), "mean": [0.0] * 6, "std": [1.0] * 6}}}}
    mean, std = eye_feature_norm(base)
    assert mean.shape == (6,) and np.all(std == 1)
    assert eye_feature_norm({"inputs": {"head_pose": [12]}}) is None
    bad = json.loads(json.dumps(base))
    bad["adaptation"]["input_normalisation"]["eye_features"]["names"] = list(reversed(EYE_FEATURE_NAMES))
    with pytest.raises(ModelError, match="names"):
        eye_feature_norm(bad)
    bad = json.loads(json.dumps(base))
    bad["adaptation"]["input_normalisation"]["eye_features"]["std"][2] = 0.0
    with pytest.raises(ModelError, match="std"):
        eye_feature_norm(bad)
    with pytest.raises(ModelError, match="18 wide but"):
        eye_feature_norm({"inputs": {"head_pose": [18]}})
    bad = json.loads(json.dumps(base))
    bad["inputs"]["head_pose"] = [12]
    with pytest.raises(ModelError, match="12 wide"):
        eye_feature_norm(bad)


def test_card_records_the_head_pose_method_the_tracker_then_uses(export, tmp_path):
    import shutil

    from webeyetrack.tracker import Tracker
    from webeyetrack.tracker.gaze_model import card_head_pose_method

    card = json.loads((export["tfjs"] / "model_card.json").read_text())
    # toy shards have no generator.head_pose_method: what every dataset before the field used
    assert card["geometry"] == {"head_pose_method": "paper"}
    assert card_head_pose_method({}) == "paper"
    with pytest.raises(ModelError, match="head_pose_method"):
        card_head_pose_method({"geometry": {"head_pose_method": "solvepnp"}})
    d = tmp_path / "model"
    shutil.copytree(export["tfjs"], d)
    card["geometry"]["head_pose_method"] = "perspective"
    (d / "model_card.json").write_text(json.dumps(card))
    tr = Tracker(model_dir=d)
    assert tr.model.head_pose_method == "perspective"
    assert tr._configure(640, 480).head_pose_method == "perspective"


def test_shards_of_two_head_pose_methods_are_refused(tmp_path):
    from webeyetrack.training.blazegaze.config import load_config
    from webeyetrack.training.blazegaze.stage1 import Prepared

    a = write_toy_shards(tmp_path / "a", n_subjects=3)
    b = write_toy_shards(tmp_path / "b", n_subjects=3, seed=1)
    man = json.loads((b / "manifest.json").read_text())
    man["generator"]["head_pose_method"] = "perspective"
    (b / "manifest.json").write_text(json.dumps(man))
    cfg = load_config(TINY, {"data": {"dirs": [str(b)]}})
    assert Prepared(cfg).head_pose_method == "perspective"
    cfg = load_config(TINY, {"data": {"dirs": [str(a), str(b)]}})
    with pytest.raises(ValueError, match="different head-pose methods"):
        Prepared(cfg)
