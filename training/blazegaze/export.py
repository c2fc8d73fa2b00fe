"""Export a trained run to TF.js LayersModels plus the model card the browser adapts by.

Writes into ``export.out_dir`` (default ``models_tfjs/blazegaze/``)::

    model.json + group1-shard*.bin     full model: (patch, head_pose) -> pog
    encoder/model.json + shards        patch -> 512-d embedding
    encoder/model.onnx                 the same encoder as ONNX (onnx_export.py; onnxruntime-web path)
    head/model.json + shards           (embedding, head_pose) -> pog   (what adapts on the device)
    keras/blazegaze.h5, encoder.h5, head.h5   the tf_keras models these came from
    model_card.json                    data, measured errors, inputs, and the adaptation procedure

Conversion uses ``tensorflowjs.converters.save_keras_model`` (TF.js Layers format).
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
import shutil
import sys
import types
from pathlib import Path

from . import keras_modules
from .config import Config
from .model import HEAD_LAYER_NAMES, BlazeGazeModels, head_input_dim
from .onnx_export import ONNX_ENCODER, save_onnx


def _finite(obj):
    """``obj`` with every non-finite float (NaN, +-inf) replaced by None (JSON null)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def _import_tfjs_converter():
    """``tensorflowjs.converters.save_keras_model``.

    tensorflowjs imports tensorflow_hub, which imports ``pkg_resources`` only for a version check;
    setuptools >= 81 no longer ships ``pkg_resources``. If it is missing, a one-function stand-in
    (``parse_version`` from ``packaging``) is registered so the converter imports.
    """
    keras_modules()
    # tensorflow_decision_forests (imported by the converter) imports IPython to print a welcome
    # banner whenever stdout is not a terminal (pytest, pipes) unless this is set.
    os.environ.setdefault("TFDF_DISABLE_WELCOME_MESSAGE", "1")
    try:
        import pkg_resources  # noqa: F401
    except ModuleNotFoundError:
        from packaging.version import parse

        shim = types.ModuleType("pkg_resources")
        shim.parse_version = parse
        sys.modules["pkg_resources"] = shim
    from tensorflowjs.converters import save_keras_model

    return save_keras_model


def save_tfjs(model, out_dir: Path) -> None:
    save_keras_model = _import_tfjs_converter()
    if out_dir.exists():
        for p in out_dir.glob("*.bin"):
            p.unlink()
        (out_dir / "model.json").unlink(missing_ok=True)
    out_dir.mkdir(parents=True, exist_ok=True)
    save_keras_model(model, str(out_dir))


def adaptation_procedure(lr: float, steps: int, support_mode: str, face_origin_scale_cm: float,
                         correction: tuple[float, float] | None = None, eye_norm: dict | None = None,
                         embedding_ridge: float | None = None, embedding_floor: dict | None = None,
                         pose_weight: float | None = None, pose_subspace: dict | None = None,
                         response_map: dict | None = None, readout_fade: tuple[float, float] | None = None) -> dict:
    """The on-device personalisation exactly as meta-training assumed it (model card section);
    ``correction`` = (gain ridge, offset ridge) of the output correction after the head steps;
    ``embedding_ridge``: the correction's embedding readout (None: none; needs ``correction``) and
    ``embedding_floor`` its variance floor (``maml.embedding_variance_floor``; needed with it);
    ``pose_weight`` and ``pose_subspace`` (``maml.embedding_pose_subspace``): the readout's
    head-movement penalty (None: none); ``response_map`` (``maml.run_response_map``): the map
    applied to the head's answers before the correction (None: none; needs ``correction``);
    ``eye_norm`` = names, mean and std of the eye features the head input carries (None: none)."""
    out = {
        "model": "head/model.json",
        "adapt_layers": list(HEAD_LAYER_NAMES),
        "frozen": "everything else (the encoder runs once per calibration frame; cache its embeddings)",
        "optimizer": "sgd",
        "learning_rate": lr,
        "steps": steps,
        "batch": "all calibration samples in one batch, every step",
        "loss": "mean over samples of the squared PoG error: mean_i sum_xy (pred_i - target_i)^2 (unit weights)",
        "start_from": "the shipped head weights (meta-learned initialisation) every time calibration restarts",
        "support_size_trained": 9,
        "calibration_protocol": (
            "support drawn from one still-head pose window, query from other head poses"
            if support_mode == "pose_group" else "support and query drawn at random (paper)"
        ),
        "input_normalisation": {
            "patch": "RGB eye patch (128x512) from the geometry core, float32 = uint8 / 255",
            "head_pose": "[R row-major (9), face_origin_cm / face_origin_scale_cm (3)]; R maps head->camera, "
                         "face origin in the camera frame (cm)",
            "face_origin_scale_cm": float(face_origin_scale_cm),
            "embedding": "output of encoder/model.json, no further normalisation",
            "pog": "normalised point of gaze in [-0.5,0.5]^2, (0,0) screen centre, +x right, +y down",
        },
    }
    if eye_norm is not None:
        norm = out["input_normalisation"]
        norm["head_pose"] = (norm["head_pose"] + "; then the eye features (eye_features.names, FrameGeometry's "
                             "eye_features) as (value - mean) / std")
        norm["eye_features"] = {"names": list(eye_norm["names"]), "mean": [float(v) for v in eye_norm["mean"]],
                                "std": [float(v) for v in eye_norm["std"]]}
    if correction is not None:
        out["output_correction"] = {
            "gain_ridge": float(correction[0]), "offset_ridge": float(correction[1]),
            "method": "after the head steps, per axis: corrected = p + gain (p - mean_p) + offset, with "
                      "offset = sum(t - p) / (N (1 + offset_ridge)) and gain = sum((t - p)(p - mean_p)) / "
                      "(sum((p - mean_p)^2) + gain_ridge N), on the adapted head's answers p to the N "
                      "calibration samples (targets t, output space); webeyetrack/tracker/correction.py",
        }
        if embedding_ridge is not None:
            if embedding_floor is None:
                raise ValueError("the embedding readout needs its variance floor (maml.embedding_variance_floor)")
            oc = out["output_correction"]
            oc["embedding_ridge"] = float(embedding_ridge)
            oc["embedding_variance_floor"] = float(embedding_floor["floor"])
            oc["embedding_variance_floor_source"] = {
                "what": "fraction x the median, over validation subjects' pose groups, of their embeddings' mean "
                        "variance per dimension", **{k: v for k, v in embedding_floor.items() if k != "floor"}}
            oc["method"] += (
                "; then the residual t - corrected of each calibration sample regressed on its embedding e: "
                "readout(e) = mean_r + (e - mean_e) W, W = Xc^T (Xc Xc^T + embedding_ridge N s I)^-1 (R - mean_r), "
                "Xc the centred embeddings, s = max(their mean variance per dimension, embedding_variance_floor), "
                "added to the corrected answer")
            if pose_weight is not None:
                if pose_subspace is None:
                    raise ValueError("the readout's head-movement penalty needs its subspace (maml.embedding_pose_subspace)")
                oc["embedding_pose_weight"] = float(pose_weight)
                oc["embedding_pose_subspace"] = {
                    "basis": [[round(float(x), 7) for x in row] for row in pose_subspace["basis"]],
                    "variances": [float(f"{v:.6g}") for v in pose_subspace["variances"]]}
                oc["embedding_pose_subspace_source"] = {
                    "what": "top principal directions of the validation subjects' per-pose-group embedding offsets, each "
                            "subject's gaze regressed out (training/blazegaze/maml.py embedding_pose_subspace)",
                    **{k: pose_subspace[k] for k in ("subjects", "pose_groups", "variance_share")}}
                oc["method"] += (
                    "; the readout minimises |Xc W - R|^2 / N + embedding_ridge s |W|^2 + embedding_pose_weight "
                    "tr(W^T P W), P = basis^T diag(variances) basis, the embedding's covariance under head movement")
            if readout_fade is not None:
                oc["embedding_readout_fade"] = {"translation_cm": float(readout_fade[0]), "rotation_deg": float(readout_fade[1])}
                oc["method"] += (
                    "; the readout's answer is weighted by exp(-(|o - o_cal|^2 / translation_cm^2 + |a - a_cal|^2 / "
                    "rotation_deg^2) / 2), o the frame's face origin (cm) and a its (yaw, pitch, roll) (deg), o_cal "
                    "and a_cal their means over the calibration samples (embedding_readout_fade)")
        elif pose_weight is not None:
            raise ValueError("the head-movement penalty acts on the embedding readout: set its ridge too")
        elif readout_fade is not None:
            raise ValueError("the readout fade acts on the embedding readout: set its ridge too")
        if response_map is not None:
            from .response_map import write_into_card

            write_into_card(out["output_correction"], response_map["knots"], {
                "what": "the meta-learned head's mean answer per target bin on the validation subjects (stage 2's "
                        "embeddings, each subject's offset removed; training/blazegaze/maml.py run_response_map)",
                "frames": response_map["frames"], "subjects": response_map["subjects"],
                "frames_per_knot": {ax: response_map["knots"][ax]["frames"] for ax in "xy"}})
    elif embedding_ridge is not None:
        raise ValueError("the embedding readout is part of the output correction: set the gain and offset ridges too")
    elif response_map is not None:
        raise ValueError("the response map is part of the output correction: set the gain and offset ridges too")
    return out


def export_run(cfg: Config, models: BlazeGazeModels | None = None, out_dir: str | Path | None = None) -> Path:
    """Export the run in ``cfg.out_dir`` (stage 1 encoder + stage 2 head) and write the model card."""
    from .maml import load_stage2
    from .stage1 import load_stage1

    out = Path(out_dir or cfg.export.out_dir)
    run = cfg.out_path
    if models is None:
        models = load_stage1(cfg)
        s2 = load_stage2(cfg, models)
    else:
        s2 = json.loads((run / "stage2" / "summary.json").read_text())
    out.mkdir(parents=True, exist_ok=True)
    kdir = out / "keras"
    kdir.mkdir(exist_ok=True)
    models.full.save(str(kdir / "blazegaze.h5"), include_optimizer=False)
    models.encoder.save(str(kdir / "encoder.h5"), include_optimizer=False)
    models.head.save(str(kdir / "head.h5"), include_optimizer=False)
    save_tfjs(models.full, out)
    save_tfjs(models.encoder, out / "encoder")
    save_onnx(models.encoder, out / ONNX_ENCODER)
    if cfg.export.export_head:
        save_tfjs(models.head, out / "head")
    s1 = json.loads((run / "stage1" / "summary.json").read_text())
    evaluations = {}
    for mode, sub in (("pose_group", "eval"), ("random", "eval-random")):
        p = run / sub / "results.json"
        if p.exists():
            r = json.loads(p.read_text())
            evaluations[mode] = {"protocol": r["protocol"], "subjects": r["subjects"], "mean": r["mean"]}
    floor = None
    if cfg.maml.correction_embedding_ridge is not None:
        from .maml import run_embedding_floor

        floor = run_embedding_floor(cfg)
    rmap = None
    if cfg.maml.correction_response_map and cfg.maml.correction_ridges() is not None:
        from .maml import run_response_map

        rmap = run_response_map(cfg, models)
    pose = None
    if cfg.maml.correction_embedding_pose_weight is not None:
        from .maml import run_embedding_pose_subspace

        pose = run_embedding_pose_subspace(cfg)
    weight_bytes = sum(p.stat().st_size for p in out.glob("*.bin"))
    chosen = s2["chosen"]
    card = {
        "name": "BlazeGaze",
        "notes": cfg.export.notes,
        "format": "webeyetrack-model-card/1",
        "exported_at": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "files": {"full": "model.json", "encoder": "encoder/model.json", "encoder_onnx": ONNX_ENCODER,
                  "head": "head/model.json" if cfg.export.export_head else None,
                  "keras": ["keras/blazegaze.h5", "keras/encoder.h5", "keras/head.h5"]},
        "inputs": {"patch": [cfg.model.patch_height, cfg.model.patch_width, 3], "head_pose": [head_input_dim(cfg.model)]},
        # how the pose inputs were computed: the tracker runs FrameGeometry with the same method
        "geometry": {"head_pose_method": (s1.get("data") or {}).get("head_pose_method") or "paper"},
        # the screen the output PoG is normalised on (cm; camera above its top centre, in its plane)
        "output_screen": {k: float(v) for k, v in cfg.data.output_screen.items()},
        "embedding_dim": models.embedding_dim,
        "parameters": {"encoder": int(models.encoder.count_params()), "head": int(models.head.count_params()),
                       "encoder_plus_head": models.inference_param_count()},
        "weight_bytes_full_model": weight_bytes,
        "architecture": cfg.to_dict()["model"],
        "adaptation": adaptation_procedure(
            float(chosen["inner_lr"]), int(chosen["inner_steps"]), chosen["support_mode"], cfg.data.face_origin_scale_cm,
            cfg.maml.correction_ridges(), (s1.get("data") or {}).get("eye_features"), cfg.maml.correction_embedding_ridge,
            floor, cfg.maml.correction_embedding_pose_weight, pose, rmap,
            None if cfg.maml.correction_readout_fade_cm is None
            else (cfg.maml.correction_readout_fade_cm, cfg.maml.correction_readout_fade_deg)),
        "training": {
            "data": s1.get("data"),
            "stage1": {"epochs_run": len(s1.get("history", [])), "best_val_gaze_loss": s1.get("best_val_gaze_loss"),
                       "config": cfg.to_dict()["stage1"], "last_epoch": (s1.get("history") or [None])[-1]},
            "stage2": {"config": s2.get("config"), "chosen": chosen, "comparison": s2.get("runs")},
        },
        # PoG error on held-out subjects (cm, degrees) per calibration protocol, mean and std over subjects
        "evaluation": evaluations or None,
    }
    # strict JSON: the browser's JSON.parse refuses NaN (a diverged rate of the MAML sweep records one)
    (out / "model_card.json").write_text(json.dumps(_finite(card), indent=2, allow_nan=False))
    return out


def clean_export(out: Path) -> None:
    """Remove an export directory (used by tests)."""
    shutil.rmtree(out, ignore_errors=True)
