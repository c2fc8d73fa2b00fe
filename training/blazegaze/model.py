"""BlazeGaze in tf_keras: BlazeBlock encoder, Conv2DTranspose decoder (stage 1 only), gaze head.

Inputs (see :func:`pose_features` and the model card):

* ``patch``: (128, 512, 3) float32 RGB eye patch from the geometry core, **divided by 255** (0..1).
* ``head_pose``: (12,) float32 = ``R.reshape(9)`` (row-major head rotation, head->camera) followed
  by ``face_origin_cm / face_origin_scale_cm`` (camera frame); with ``model.eye_features`` (18,):
  then the six landmark eye features standardised by the card's mean and std
  (:func:`eye_feature_inputs`). The input keeps the name ``head_pose`` either way.

Output ``pog``: (2,) normalised point of gaze in [-0.5, 0.5]^2, (0, 0) screen centre, +x right, +y down.

The encoder maps the patch to a 512-d embedding: a stride-2 stem and four stride-2 stages take 128x512 to
4x16 (``model.stem_stride`` / ``stage_strides`` move the downsampling earlier), a 1x1
conv to 8 channels and a Flatten give 4*16*8 = 512 numbers that keep the spatial layout (where the
irises are matters for gaze). Stride-2 skips use max-pooling plus a 1x1 projection when the channel
count grows: no Lambda layers, so TF.js 4.22 loads the converted model.

The gaze-head layers are shared by three flat functional models (no nesting, which TF.js handles
poorly): the full model (patch, head_pose -> pog), the encoder (patch -> embedding) and the head
(embedding, head_pose -> pog). On-device adaptation trains only the head on cached embeddings.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from webeyetrack.geometry.frame import EYE_FEATURE_NAMES
from webeyetrack.tracker.gaze_model import POSE_DIM  # the input contract the trackers build; one definition

from . import keras_modules
from .config import ModelConfig

#: Number of landmark eye features appended to the pose input when ``model.eye_features`` is on.
EYE_FEATURE_DIM = len(EYE_FEATURE_NAMES)
EMBEDDING_NAME = "embedding"
HEAD_LAYER_NAMES = ("head_dense_1", "head_dense_2", "head_out")


def pose_features(head_R: np.ndarray, face_origin_cm: np.ndarray, scale_cm: float) -> np.ndarray:
    """Gaze-head pose input: (N, 12) = [R row-major (9), face_origin_cm / scale_cm (3)].

    ``head_R`` (N, 3, 3) maps head-frame points into the camera frame; ``face_origin_cm`` (N, 3)
    is in the camera frame, cm.
    """
    R = np.asarray(head_R, dtype=np.float32)
    t = np.asarray(face_origin_cm, dtype=np.float32)
    if R.ndim != 3 or R.shape[1:] != (3, 3) or t.shape != (R.shape[0], 3):
        raise ValueError(f"pose_features: need R (N,3,3) and t (N,3), got {R.shape} and {t.shape}")
    return np.concatenate([R.reshape(-1, 9), t / np.float32(scale_cm)], axis=1).astype(np.float32)


def head_input_dim(cfg: ModelConfig) -> int:
    """Width of the head's second input: the pose (12), plus the eye features when enabled."""
    return POSE_DIM + (EYE_FEATURE_DIM if cfg.eye_features else 0)


def eye_feature_inputs(eye_features: np.ndarray, mean: np.ndarray, std: np.ndarray) -> np.ndarray:
    """(N, 6) standardised eye features: (x - mean) / std, the values appended to the pose input."""
    x = np.asarray(eye_features, dtype=np.float32)
    if x.ndim != 2 or x.shape[1] != EYE_FEATURE_DIM:
        raise ValueError(f"eye features: need (N, {EYE_FEATURE_DIM}), got {x.shape} (a dataset written before "
                         "they were a column? regenerate it)")
    return ((x - np.asarray(mean, np.float32)) / np.asarray(std, np.float32)).astype(np.float32)


@dataclass
class BlazeGazeModels:
    """The models sharing one set of weights."""

    train: Any  #: (patch, head_pose) -> [pog, reconstruction, embedding]
    full: Any  #: (patch, head_pose) -> pog
    encoder: Any  #: patch -> embedding (512)
    head: Any  #: (embedding, head_pose) -> pog
    decoder_layers: list[str]

    @property
    def embedding_dim(self) -> int:
        return int(self.encoder.output_shape[-1])

    def inference_param_count(self) -> int:
        """Parameters of encoder + head (what ships), excluding the decoder."""
        return int(self.encoder.count_params() + self.head.count_params())


def _blaze_block(keras, x, out_ch: int, stride: int, kernel: int, name: str, double: bool):
    """A BlazeBlock: depthwise-separable conv(s) with a residual skip, then ReLU."""
    L = keras.layers
    in_ch = int(x.shape[-1])
    y = L.DepthwiseConv2D(kernel, strides=stride, padding="same", name=f"{name}_dw1")(x)
    if double:
        mid = max(out_ch // 4, 4)
        y = L.Conv2D(mid, 1, name=f"{name}_pw1")(y)
        y = L.ReLU(name=f"{name}_relu1")(y)
        y = L.DepthwiseConv2D(kernel, padding="same", name=f"{name}_dw2")(y)
    y = L.Conv2D(out_ch, 1, name=f"{name}_pw{2 if double else 1}_out")(y)
    skip = x
    if stride == 2:
        skip = L.MaxPooling2D(2, name=f"{name}_pool")(skip)
    if in_ch != out_ch:
        skip = L.Conv2D(out_ch, 1, use_bias=False, name=f"{name}_proj")(skip)
    y = L.Add(name=f"{name}_add")([y, skip])
    return L.ReLU(name=f"{name}_relu")(y)


def build_models(cfg: ModelConfig) -> BlazeGazeModels:
    """Build the BlazeGaze models for ``cfg`` (fresh random weights)."""
    _, keras = keras_modules()
    L = keras.layers
    H, W = cfg.patch_height, cfg.patch_width
    patch = keras.Input((H, W, 3), name="patch")
    pose = keras.Input((head_input_dim(cfg),), name="head_pose")

    if len(cfg.stage_strides) != len(cfg.stage_channels):
        raise ValueError(f"model.stage_strides needs one stride per stage ({len(cfg.stage_channels)}), "
                         f"got {cfg.stage_strides}")
    total = cfg.stem_stride * int(np.prod(cfg.stage_strides))
    if H % total or W % total or total != 2 ** len(cfg.decoder_channels):
        raise ValueError(f"model: the encoder downsamples by {total} (stem_stride x stage_strides); the patch "
                         f"{H}x{W} must divide by it and the decoder's {len(cfg.decoder_channels)} stride-2 "
                         f"layers must undo it")
    if cfg.stem_kernel < cfg.stem_stride:
        raise ValueError(f"model.stem_kernel ({cfg.stem_kernel}) must be at least model.stem_stride "
                         f"({cfg.stem_stride}): TF.js's wasm backend computes such a conv wrongly")
    x = L.Conv2D(cfg.stem_channels, cfg.stem_kernel, strides=cfg.stem_stride, padding="same", name="stem")(patch)
    x = L.ReLU(name="stem_relu")(x)
    for i, ch in enumerate(cfg.stage_channels):
        stride = int(cfg.stage_strides[i])
        double = i >= 3
        k = cfg.kernel_of(i)
        x = _blaze_block(keras, x, ch, stride, k, f"s{i}b0", double)
        for j in range(1, cfg.blocks_per_stage + (1 if i == 0 else 0)):
            x = _blaze_block(keras, x, ch, 1, k, f"s{i}b{j}", double)
    x = L.Conv2D(cfg.embedding_channels, 1, name="embed_conv")(x)
    emb = L.Flatten(name=EMBEDDING_NAME)(x)
    enc_shape = tuple(int(s) for s in x.shape[1:])

    # Gaze head: layers created once, applied to the encoder output and to a bare embedding input.
    head_layers = [L.Concatenate(name="head_concat")]
    for i, units in enumerate(cfg.head_units):
        head_layers.append(L.Dense(units, activation="relu", name=HEAD_LAYER_NAMES[i]))
    head_layers.append(L.Dense(2, name="head_out"))

    def head(e, p):
        h = head_layers[0]([e, p])
        for layer in head_layers[1:]:
            h = layer(h)
        return h

    pog = head(emb, pose)
    # Stage 1 trains through a dropped-out embedding (if asked); the exported models never see it.
    pog_train = pog
    if cfg.embedding_dropout > 0:
        pog_train = head(L.Dropout(cfg.embedding_dropout, name="embedding_dropout")(emb), pose)

    # Decoder (stage 1 only): mirror of the encoder with Conv2DTranspose.
    d = L.Reshape(enc_shape, name="dec_reshape")(emb)
    dec_names = ["dec_reshape"]
    for i, ch in enumerate(cfg.decoder_channels):
        name = f"dec_up{i}"
        d = L.Conv2DTranspose(ch, 3, strides=2, padding="same", activation="relu", name=name)(d)
        dec_names.append(name)
    recon = L.Conv2D(3, 3, padding="same", activation="sigmoid", name="reconstruction")(d)
    dec_names.append("reconstruction")

    train = keras.Model([patch, pose], [pog_train, recon, emb], name="blazegaze_train")
    full = keras.Model([patch, pose], pog, name="blazegaze")
    encoder = keras.Model(patch, emb, name="blazegaze_encoder")
    emb_in = keras.Input((int(emb.shape[-1]),), name="embedding_in")
    pose_in = keras.Input((head_input_dim(cfg),), name="head_pose")
    head_model = keras.Model([emb_in, pose_in], head(emb_in, pose_in), name="blazegaze_head")
    return BlazeGazeModels(train=train, full=full, encoder=encoder, head=head_model, decoder_layers=dec_names)


def head_weights(models: BlazeGazeModels) -> list[np.ndarray]:
    """Head weights in layer order [W1, b1, W2, b2, W3, b3] (kernels are (in, out))."""
    return [np.asarray(w) for w in models.head.get_weights()]


def head_forward_np(weights: list[np.ndarray], emb: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """NumPy forward pass of the gaze head (same maths as the Keras/TF.js layers)."""
    h = np.concatenate([emb, pose], axis=1).astype(np.float32)
    n = len(weights) // 2
    for i in range(n):
        h = h @ weights[2 * i] + weights[2 * i + 1]
        if i < n - 1:
            h = np.maximum(h, 0)
    return h
