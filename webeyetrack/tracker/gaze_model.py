"""BlazeGaze in Python for the tracker: encoder + gaze head from an export directory, and the
model card's on-device adaptation (the same procedure the browser runs, see
``web/src/tracker/gaze_model.js``).

Reads ``model_card.json`` and the tf_keras files it lists (``keras/encoder.h5``,
``keras/head.h5``). TensorFlow is imported only when a model is loaded.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from webeyetrack import constants
from webeyetrack.geometry.frame import EYE_FEATURE_NAMES
from webeyetrack.geometry.head_pose import euler_angles_deg
from webeyetrack.geometry.screen import Screen

from .correction import OutputCorrection, card_correction_options, fit_output_correction

#: Width of the head-pose part of the head input: R (9) and the scaled face origin (3).
POSE_DIM = 12


class ModelError(Exception):
    """A missing or unusable model directory (message says what to do)."""


def face_origin_scale(card: dict) -> float:
    """The card's ``adaptation.input_normalisation.face_origin_scale_cm``: the head-pose input's
    face origin is ``face_origin_cm / face_origin_scale_cm`` (a positive, finite number of cm)."""
    value = ((card.get("adaptation") or {}).get("input_normalisation") or {}).get("face_origin_scale_cm")
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value <= 0:
        raise ModelError("model card: the face-origin scale adaptation.input_normalisation.face_origin_scale_cm must be "
                         f"a positive number of cm (got {value!r}; cards exported before it was a field need a re-export)")
    return float(value)


def card_head_pose_method(card: dict) -> str:
    """The head-pose method the model's pose inputs were computed with (card ``geometry``); cards
    written before the field existed were all trained on ``"paper"``."""
    method = (card.get("geometry") or {}).get("head_pose_method", "paper")
    if method not in constants.HEAD_POSE_METHODS:
        raise ModelError(f"model card: geometry.head_pose_method {method!r} is not one of {list(constants.HEAD_POSE_METHODS)}")
    return method


def eye_feature_norm(card: dict) -> tuple[np.ndarray, np.ndarray] | None:
    """The card's ``adaptation.input_normalisation.eye_features`` as (mean, std), or None when the
    head takes no eye features. Its names must be FrameGeometry's, in order, and the head input
    (``inputs.head_pose``) 12 + 6 values wide."""
    norm = ((card.get("adaptation") or {}).get("input_normalisation") or {}).get("eye_features")
    width = ((card.get("inputs") or {}).get("head_pose") or [POSE_DIM])[0]
    if norm is None:
        if width != POSE_DIM:
            raise ModelError(f"model card: the head input is {width} wide but the card gives no eye-feature normalisation")
        return None
    names = tuple(norm.get("names") or ())
    if names != EYE_FEATURE_NAMES:
        raise ModelError(f"model card: eye_features.names {list(names)} are not this tracker's {list(EYE_FEATURE_NAMES)}")
    try:
        mean = np.asarray(norm["mean"], np.float32).reshape(len(names))
        std = np.asarray(norm["std"], np.float32).reshape(len(names))
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelError("model card: eye_features needs a mean and a std per feature") from exc
    if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(std)) and np.all(std > 0)):
        raise ModelError("model card: eye_features mean must be finite and std positive")
    if width != POSE_DIM + len(names):
        raise ModelError(f"model card: the head input is {width} wide, not {POSE_DIM} + {len(names)} eye features")
    return mean, std


def check_card(card: dict) -> dict:
    if not isinstance(card, dict) or card.get("format") != "webeyetrack-model-card/1":
        raise ModelError(f"not a BlazeGaze model card (format {card.get('format') if isinstance(card, dict) else None!r})")
    a = card.get("adaptation") or {}
    if not a.get("adapt_layers"):
        raise ModelError("model card: adaptation.adapt_layers missing")
    if a.get("optimizer") != "sgd":
        raise ModelError(f"model card: optimizer {a.get('optimizer')!r} is not supported (only sgd)")
    if not (a.get("learning_rate", 0) > 0 and int(a.get("steps", 0)) > 0):
        raise ModelError("model card: adaptation.learning_rate and steps must be positive")
    face_origin_scale(card)
    eye_feature_norm(card)
    card_head_pose_method(card)
    try:
        card_correction_options(card)
    except ValueError as exc:
        raise ModelError(str(exc)) from exc
    return card


def pose_vector(R, face_origin_cm, scale_cm: float, eye_features=None,
                eye_norm: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """The head's second input: (12,) float32 [R row-major (9), face_origin_cm / scale_cm (3)], then,
    for a model whose card has ``eye_norm`` (:func:`eye_feature_norm`), the frame's eye features as
    (value - mean) / std (18 in all)."""
    R = np.asarray(R, dtype=np.float32).reshape(9)
    t = np.asarray(face_origin_cm, dtype=np.float32) / np.float32(scale_cm)
    parts = [R, t]
    if eye_norm is not None:
        if eye_features is None:
            raise ValueError("this model's head takes the eye features: pass FrameFeatures.eye_features")
        mean, std = eye_norm
        parts.append((np.asarray(eye_features, np.float32).reshape(len(mean)) - mean) / std)
    return np.concatenate(parts).astype(np.float32)


def head_pose_of_input(pose, scale_cm: float) -> np.ndarray:
    """The head pose the readout fade reads (correction.HEAD_POSE_DIM values: face origin cm, then
    :func:`webeyetrack.geometry.head_pose.euler_angles_deg`) of head input(s) ``pose`` (..., >= 12:
    :func:`pose_vector`'s R row-major and face origin / scale_cm)."""
    x = np.asarray(pose, dtype=np.float64)
    flat = x.reshape(-1, x.shape[-1])
    angles = np.array([euler_angles_deg(row[:9].reshape(3, 3)) for row in flat]).reshape(*x.shape[:-1], 3)
    return np.concatenate([x[..., 9:12] * scale_cm, angles], axis=-1)


@dataclass
class AdaptResult:
    samples: int
    steps: int
    learning_rate: float
    start_loss: float
    final_loss: float
    ms: float
    #: the output correction fitted after the head steps (None: the card has none)
    correction: OutputCorrection | None = None


def output_screen(card: dict) -> Screen:
    """The screen the model's PoG is normalised on (card ``output_screen``; cards written before it
    existed were all trained on the default screen)."""
    sc = card.get("output_screen") or {}
    try:
        return Screen(width_cm=float(sc.get("width_cm", constants.DEFAULT_SCREEN_WIDTH_CM)),
                      height_cm=float(sc.get("height_cm", constants.DEFAULT_SCREEN_HEIGHT_CM)),
                      camera_offset_cm=float(sc.get("camera_offset_cm", constants.DEFAULT_CAMERA_OFFSET_CM)))
    except (TypeError, ValueError) as exc:
        raise ModelError(f"model card: bad output_screen {sc!r}") from exc


def _load_keras(keras, path: Path):
    try:
        return keras.models.load_model(str(path), compile=False)
    except Exception as exc:  # noqa: BLE001 - h5py and Keras raise OSError, ValueError, KeyError, TypeError ...
        raise ModelError(f"cannot load {path}: {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''} "
                         "(a damaged or incomplete export? export the model again)") from exc


class GazeModel:
    """Encoder (patch -> embedding) and head ((embedding, pose) -> PoG) with personalisation."""

    def __init__(self, model_dir: str | Path):
        d = Path(model_dir)
        card_path = d / "model_card.json"
        if not card_path.is_file():
            raise ModelError(f"no BlazeGaze model in {d}: model_card.json is missing (train and `webeyetrack export` one, "
                             "or pass --model DIR)")
        self.card = check_card(json.loads(card_path.read_text()))
        keras_files = {Path(p).name: d / p for p in (self.card.get("files") or {}).get("keras") or []}
        enc, head = keras_files.get("encoder.h5"), keras_files.get("head.h5")
        if not enc or not head or not enc.is_file() or not head.is_file():
            raise ModelError(f"{d}: the model card lists no keras/encoder.h5 and keras/head.h5 (needed by the Python tracker)")
        os.environ["TF_USE_LEGACY_KERAS"] = "1"
        os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
        import tensorflow as tf
        import tf_keras as keras

        self.tf = tf
        self.encoder, self.head = _load_keras(keras, enc), _load_keras(keras, head)
        self.pose_scale_cm = face_origin_scale(self.card)
        #: (mean, std) of the eye features the head input carries; None when it takes none
        self.eye_norm = eye_feature_norm(self.card)
        #: FrameGeometry's head-pose method for this model's inputs
        self.head_pose_method = card_head_pose_method(self.card)
        self.screen = output_screen(self.card)
        names = {layer.name for layer in self.head.layers}
        missing = [n for n in self.card["adaptation"]["adapt_layers"] if n not in names]
        if missing:
            raise ModelError(f"model card: adapt layers {missing} are not in the head model")
        self.initial_head = [w.copy() for w in self.head.get_weights()]
        self.correction_options = card_correction_options(self.card)
        self.correction: OutputCorrection | None = None
        self.personalised = False
        self._encode = tf.function(lambda x: self.encoder(x, training=False))
        self._head = tf.function(lambda e, p: self.head([e, p], training=False))

    def head_input(self, R, face_origin_cm, eye_features=None) -> np.ndarray:
        """This model's head input for one frame (:func:`pose_vector` with the card's scales)."""
        return pose_vector(R, face_origin_cm, self.pose_scale_cm, eye_features, self.eye_norm)

    @property
    def test_fixture(self) -> bool:
        return bool(self.card.get("test_fixture"))

    def embed(self, patch_uint8: np.ndarray) -> np.ndarray:
        x = np.asarray(patch_uint8, dtype=np.float32)[None] / np.float32(255.0)
        return self._encode(x).numpy()[0]

    def predict(self, embedding: np.ndarray, pose: np.ndarray) -> tuple[float, float]:
        out = self._head(np.asarray(embedding, np.float32)[None], np.asarray(pose, np.float32)[None]).numpy()[0]
        if self.correction is not None:
            head = head_pose_of_input(pose, self.pose_scale_cm) if self.correction.fade is not None else None
            out = self.correction.apply(out, embedding, head)
        return float(out[0]), float(out[1])

    def reset_head(self) -> None:
        self.head.set_weights(self.initial_head)
        self.correction = None
        self.personalised = False

    def adapt(self, embeddings: np.ndarray, poses: np.ndarray, targets: np.ndarray) -> AdaptResult:
        """The card's procedure: from the shipped head, ``steps`` SGD steps at ``learning_rate`` on
        the ``adapt_layers`` with loss mean_i sum_xy (pred - target)^2, all samples in one batch;
        then, when the card has ``output_correction``, the per-axis correction of
        :mod:`webeyetrack.tracker.correction` fitted on the adapted head's answers."""
        tf = self.tf
        if len(embeddings) == 0:
            raise ValueError("adapt: no calibration samples")
        a = self.card["adaptation"]
        t0 = time.perf_counter()
        self.head.set_weights(self.initial_head)
        self.correction = None
        e = tf.constant(np.asarray(embeddings, np.float32))
        p = tf.constant(np.asarray(poses, np.float32))
        y = tf.constant(np.asarray(targets, np.float32))
        names = set(a["adapt_layers"])
        variables = [w for layer in self.head.layers if layer.name in names for w in layer.trainable_weights]
        lr = float(a["learning_rate"])

        def loss_fn():
            return tf.reduce_mean(tf.reduce_sum(tf.square(self.head([e, p], training=True) - y), axis=-1))

        start = float(loss_fn())
        for _ in range(int(a["steps"])):
            with tf.GradientTape() as tape:
                loss = loss_fn()
            for v, g in zip(variables, tape.gradient(loss, variables), strict=True):
                v.assign_sub(lr * g)
        final = float(loss_fn())
        if self.correction_options is not None:
            pred = self.head([e, p], training=False).numpy()
            self.correction = fit_output_correction(pred, targets, **self.correction_options, embeddings=embeddings,
                                                    head_poses=head_pose_of_input(poses, self.pose_scale_cm))
        self.personalised = True
        return AdaptResult(len(embeddings), int(a["steps"]), lr, start, final, 1000 * (time.perf_counter() - t0),
                           self.correction)
