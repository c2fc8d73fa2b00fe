"""The ONNX encoder export (training/blazegaze/onnx_export.py): the shipped encoder/model.onnx is
exactly what the exporter writes from the shipped keras/encoder.h5 (so it is reproducible and not
stale), its structure is what onnxruntime-web is given (NCHW input, embedding output, only plain
operators), and layers the exporter cannot express are refused instead of exported wrongly.
Numerical parity with TF.js is checked in web/test/unit/onnx_encoder_parity.test.js."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from webeyetrack.training.blazegaze import keras_modules
from webeyetrack.training.blazegaze.onnx_export import ONNX_ENCODER, _same_pads, encoder_to_onnx

ROOT = Path(__file__).resolve().parents[2]
MODEL = ROOT / "models_tfjs" / "blazegaze"



def test_shipped_onnx_encoder_is_the_exporters_output():
    _, keras = keras_modules()
    enc = keras.models.load_model(str(MODEL / "keras" / "encoder.h5"), compile=False)
    card = json.loads((MODEL / "model_card.json").read_text())
    assert card["files"]["encoder_onnx"] == ONNX_ENCODER
    blob = encoder_to_onnx(enc)
    assert blob == (MODEL / ONNX_ENCODER).read_bytes(), (
        "models_tfjs/blazegaze/encoder/model.onnx is stale: "
        "run .venv/bin/python -m webeyetrack.training.blazegaze.onnx_export")
    # deterministic, and the NHWC variant differs only by the leading Transpose
    assert encoder_to_onnx(enc) == blob
    nhwc = encoder_to_onnx(enc, "nhwc")
    assert b"patch__to_nchw" in nhwc and b"patch__to_nchw" not in blob
    for op in (b"Conv", b"MaxPool", b"Add", b"Relu", b"Transpose", b"Reshape"):
        assert op in blob
    # every weight is in the file (float32)
    assert len(blob) > 4 * enc.count_params()


def test_tf_same_padding():
    # TF pads the extra row/column at the end (SAME_UPPER); 128 rows, 3x3 stride 2 -> (0, 1)
    assert _same_pads(128, 3, 2) == (0, 1)
    assert _same_pads(64, 5, 2) == (1, 2)
    assert _same_pads(64, 5, 1) == (2, 2)
    assert _same_pads(7, 1, 1) == (0, 0)


@pytest.mark.parametrize("layer", ["batchnorm", "sigmoid", "stride_pool_same"])
def test_unsupported_layers_are_refused(layer):
    _, keras = keras_modules()
    L = keras.layers
    x_in = keras.Input((16, 32, 3), name="patch")
    if layer == "batchnorm":
        x = L.BatchNormalization(name="bn")(L.Conv2D(4, 3, padding="same", name="c")(x_in))
    elif layer == "sigmoid":
        x = L.Conv2D(4, 3, padding="same", activation="sigmoid", name="c")(x_in)
    else:
        x = L.MaxPooling2D(2, padding="same", name="p")(x_in)
    enc = keras.Model(x_in, L.Flatten(name="embedding")(x))
    with pytest.raises(ValueError, match="not supported"):
        encoder_to_onnx(enc)
