"""The face-origin scale is a field of the model card (``adaptation.input_normalisation.
face_origin_scale_cm``), checked like the rest of the card, never parsed out of its prose."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from webeyetrack import paths
from webeyetrack.tracker.gaze_model import ModelError, check_card, face_origin_scale

SHIPPED = paths.MODELS_TFJS / "blazegaze" / "model_card.json"
FIXTURE = Path(__file__).resolve().parent / "tracker" / "fixtures" / "test_model" / "model_card.json"


@pytest.mark.parametrize("path", [SHIPPED, FIXTURE])
def test_cards_carry_the_scale_as_a_number(path):
    card = json.loads(path.read_text())
    assert card["adaptation"]["input_normalisation"]["face_origin_scale_cm"] == 50.0
    assert face_origin_scale(check_card(card)) == 50.0


@pytest.mark.parametrize("bad", [None, "50", True, 0, -3.0, float("inf"), float("nan")])
def test_a_missing_or_bad_scale_is_refused(bad):
    card = json.loads(SHIPPED.read_text())
    norm = card["adaptation"]["input_normalisation"]
    if bad is None:
        del norm["face_origin_scale_cm"]
    else:
        norm["face_origin_scale_cm"] = bad
    with pytest.raises(ModelError, match="face-origin scale"):
        check_card(card)


def test_the_prose_is_not_the_contract():
    card = json.loads(SHIPPED.read_text())
    old = copy.deepcopy(card)
    del old["adaptation"]["input_normalisation"]["face_origin_scale_cm"]
    old["adaptation"]["input_normalisation"]["head_pose"] = "[R row-major (9), face_origin_cm / 50 (3)]"
    with pytest.raises(ModelError, match="re-export"):
        face_origin_scale(old)


def test_export_writes_the_field():
    from webeyetrack.training.blazegaze.export import adaptation_procedure

    a = adaptation_procedure(0.01, 5, "random", 42.5)
    assert a["input_normalisation"]["face_origin_scale_cm"] == 42.5
    assert "42.5" not in a["input_normalisation"]["head_pose"]


def test_export_writes_the_embedding_readout_inside_the_correction():
    from webeyetrack.training.blazegaze.export import adaptation_procedure

    from webeyetrack.tracker.correction import card_correction_options

    floor = {"floor": 4e-5, "fraction": 0.5, "median_pose_group_variance": 8e-5, "pose_groups": 12}
    a = adaptation_procedure(0.01, 5, "random", 50.0, (0.003, 0.0), None, 8.0, floor)
    assert a["output_correction"]["embedding_ridge"] == 8.0 and "embedding" in a["output_correction"]["method"]
    assert a["output_correction"]["embedding_variance_floor_source"]["pose_groups"] == 12
    assert card_correction_options({"adaptation": a}) == {"gain_ridge": 0.003, "offset_ridge": 0.0, "embedding_ridge": 8.0,
                                                          "embedding_variance_floor": 4e-5}
    with pytest.raises(ValueError, match="variance floor"):
        adaptation_procedure(0.01, 5, "random", 50.0, (0.003, 0.0), None, 8.0)
    assert "embedding_ridge" not in adaptation_procedure(0.01, 5, "random", 50.0, (0.003, 0.0))["output_correction"]
    with pytest.raises(ValueError, match="part of the output correction"):
        adaptation_procedure(0.01, 5, "random", 50.0, None, None, 8.0)
    # the readout's head-movement penalty: needs its subspace, and the readout it acts on
    import numpy as np

    sub = {"basis": np.eye(3, 5), "variances": np.array([3e-3, 2e-3, 1e-3]), "subjects": 9, "pose_groups": 100,
           "variance_share": 0.8}
    a = adaptation_procedure(0.01, 5, "random", 50.0, (0.003, 0.0), None, 8.0, floor, 16.0, sub)
    opts = card_correction_options({"adaptation": a})
    assert opts["embedding_pose_weight"] == 16.0 and opts["embedding_pose_subspace"].dim == 5
    assert a["output_correction"]["embedding_pose_subspace_source"]["pose_groups"] == 100
    with pytest.raises(ValueError, match="subspace"):
        adaptation_procedure(0.01, 5, "random", 50.0, (0.003, 0.0), None, 8.0, floor, 16.0)
    with pytest.raises(ValueError, match="embedding readout"):
        adaptation_procedure(0.01, 5, "random", 50.0, (0.003, 0.0), None, None, None, 16.0, sub)


def test_export_writes_the_readout_fade_inside_the_correction():
    from webeyetrack.training.blazegaze.export import adaptation_procedure

    from webeyetrack.tracker.correction import card_correction_options

    floor = {"floor": 4e-5, "fraction": 0.5, "median_pose_group_variance": 8e-5, "pose_groups": 12}
    a = adaptation_procedure(0.01, 5, "random", 50.0, (0.003, 0.0), None, 8.0, floor, readout_fade=(3.0, 5.0))
    oc = a["output_correction"]
    assert oc["embedding_readout_fade"] == {"translation_cm": 3.0, "rotation_deg": 5.0} and "embedding_readout_fade" in oc["method"]
    assert card_correction_options({"adaptation": a})["readout_fade"] == (3.0, 5.0)
    with pytest.raises(ValueError, match="readout fade"):
        adaptation_procedure(0.01, 5, "random", 50.0, (0.003, 0.0), readout_fade=(3.0, 5.0))
