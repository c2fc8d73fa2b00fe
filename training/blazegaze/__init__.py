"""BlazeGaze: the eye-patch + head-pose gaze model, its two-stage training, export and evaluation.

Modules: ``config`` (all defaults), ``model`` (Keras layers), ``losses``, ``data`` (contract-(2)
shards), ``stage1`` (representation learning), ``maml`` (first-order MAML of the gaze head),
``export`` (TF.js + model card), ``baselines`` (WebGazer ridge, landmark-geometry ridge),
``evaluate`` (held-out k-shot errors), ``cli`` (``webeyetrack train/export/eval``).

TensorFlow is imported lazily through :func:`keras_modules` so that the CLI stays fast and so that
``TF_USE_LEGACY_KERAS=1`` is always set before TensorFlow loads (tf_keras, not Keras 3, is what
converts to a TF.js LayersModel).
"""

from __future__ import annotations

import os

_MODULES: tuple | None = None


def keras_modules():
    """Return ``(tf, keras)`` with ``keras`` = tf_keras (legacy Keras 2), importing them once."""
    global _MODULES
    if _MODULES is not None:
        return _MODULES
    os.environ["TF_USE_LEGACY_KERAS"] = "1"
    os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
    import tensorflow as tf
    import tf_keras as keras

    _MODULES = (tf, keras)
    return _MODULES
