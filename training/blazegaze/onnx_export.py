"""Write the BlazeGaze encoder as an ONNX model for onnxruntime-web (the browser's fast encoder path).

    .venv/bin/python -m webeyetrack.training.blazegaze.onnx_export [MODEL_DIR]

reads ``MODEL_DIR/keras/encoder.h5`` (default ``models_tfjs/blazegaze``), writes
``MODEL_DIR/encoder/model.onnx`` and names it in the model card (``files.encoder_onnx``);
``export.export_run`` does the same on every export. The output is deterministic (same .h5, same
bytes), which ``tests/blazegaze/test_onnx_export.py`` checks against the shipped file.

The ONNX file is written directly (protobuf wire format, no ``onnx`` / ``tf2onnx`` package: the
current ``onnx`` wheels need protobuf >= 6, which mediapipe 0.10.21 cannot take, and the graph is
a handful of plain operators). It computes exactly the Keras encoder's function:

* input ``patch`` [1, H, W, 3] float32 (uint8 / 255, NHWC like the TF.js encoder), one Transpose
  to NCHW, the layers in Keras's order (Conv2D / DepthwiseConv2D with TF's "same" padding written
  out as explicit pads, MaxPool, Add, Relu), a Transpose back to NHWC and a Reshape, so the
  ``embedding`` [1, D] has Keras's Flatten order;
* weights float32, transposed from Keras's HWIO / HWC1 to ONNX's OIHW;
* opset 13, no fused or vendor operators, so any ONNX runtime can run it.

Only the layer types the encoder uses are supported; anything else is a clear error.
"""

from __future__ import annotations

import json
import struct
import sys
from pathlib import Path

import numpy as np

OPSET = 13
IR_VERSION = 7  # the IR of opset 13 (ONNX 1.8)
FLOAT = 1  # TensorProto.FLOAT
INT64 = 7  # TensorProto.INT64
ATTR_INT, ATTR_INTS = 2, 7  # AttributeProto.INT, INTS


# ---- protobuf wire format (just what ModelProto needs) ----

def _varint(n: int) -> bytes:
    if n < 0:
        n += 1 << 64
    out = bytearray()
    while True:
        b = n & 0x7F
        n >>= 7
        if n:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def _key(field: int, wire: int) -> bytes:
    return _varint((field << 3) | wire)


def _int(field: int, v: int) -> bytes:
    return _key(field, 0) + _varint(int(v))


def _bytes(field: int, b: bytes) -> bytes:
    return _key(field, 2) + _varint(len(b)) + b


def _str(field: int, s: str) -> bytes:
    return _bytes(field, s.encode())


def _attr_int(name: str, v: int) -> bytes:
    return _str(1, name) + _int(3, v) + _int(20, ATTR_INT)


def _attr_ints(name: str, vs) -> bytes:
    return _str(1, name) + b"".join(_int(8, v) for v in vs) + _int(20, ATTR_INTS)


def _node(op: str, inputs: list[str], outputs: list[str], name: str, attrs: list[bytes] = ()) -> bytes:
    b = b"".join(_str(1, i) for i in inputs) + b"".join(_str(2, o) for o in outputs) + _str(3, name) + _str(4, op)
    return b + b"".join(_bytes(5, a) for a in attrs)


def _tensor(name: str, arr: np.ndarray) -> bytes:
    if arr.dtype == np.float32:
        dtype = FLOAT
    elif arr.dtype == np.int64:
        dtype = INT64
    else:
        raise TypeError(f"initializer {name}: dtype {arr.dtype} not supported")
    dims = b"".join(_int(1, d) for d in arr.shape)
    return dims + _int(2, dtype) + _str(8, name) + _bytes(9, np.ascontiguousarray(arr).astype(arr.dtype.newbyteorder("<")).tobytes())


def _value_info(name: str, shape) -> bytes:
    dims = b"".join(_bytes(1, _int(1, d)) for d in shape)
    tensor_type = _int(1, FLOAT) + _bytes(2, dims)
    return _str(1, name) + _bytes(2, _bytes(1, tensor_type))


# ---- Keras encoder -> ONNX graph ----

def _same_pads(size: int, k: int, s: int) -> tuple[int, int]:
    """TF's "same" padding (before, after) along one axis."""
    out = -(-size // s)
    total = max((out - 1) * s + k - size, 0)
    return total // 2, total - total // 2


def encoder_to_onnx(encoder, input_layout: str = "nchw") -> bytes:
    """Serialized ONNX ModelProto of a tf_keras functional encoder (patch -> flat embedding).

    ``input_layout`` "nchw": the input is [1, C, H, W] (the caller writes the planes while it
    converts the uint8 patch to float, which costs nothing extra and saves the runtime a transpose);
    "nhwc": [1, H, W, C] like the Keras/TF.js encoder, with a Transpose node first."""
    if input_layout not in ("nchw", "nhwc"):
        raise ValueError(f"input_layout must be nchw or nhwc, not {input_layout!r}")
    cfg = encoder.get_config()
    layers = cfg["layers"]
    if len(cfg["input_layers"]) != 1 or len(cfg["output_layers"]) != 1:
        raise ValueError("encoder must have one input and one output")
    nodes: list[bytes] = []
    inits: list[bytes] = []
    shapes: dict[str, tuple[int, int, int]] = {}  # Keras layer name -> (C, H, W) of its NCHW output
    in_name = cfg["input_layers"][0][0]
    out_name = cfg["output_layers"][0][0]
    h0, w0, c0 = (int(d) for d in encoder.input_shape[1:])

    def inbound(layer) -> list[str]:
        nodes_in = layer["inbound_nodes"]
        if len(nodes_in) != 1:
            raise ValueError(f"layer {layer['name']}: shared layers are not supported")
        return [i[0] for i in nodes_in[0]]

    for layer in layers:
        cls, name, lc = layer["class_name"], layer["name"], layer["config"]
        if cls == "InputLayer":
            if input_layout == "nhwc":
                nodes.append(_node("Transpose", [name], [f"{name}__nchw"], f"{name}__to_nchw", [_attr_ints("perm", [0, 3, 1, 2])]))
            shapes[name] = (c0, h0, w0)
            continue
        srcs = inbound(layer)
        ins = [f"{s}__nchw" if s == in_name and input_layout == "nhwc" else s for s in srcs]
        c, h, w = shapes[srcs[0]]
        act = lc.get("activation", "linear")
        if act not in ("linear", None):
            raise ValueError(f"layer {name}: activation {act} not supported (use a separate ReLU layer)")
        if cls in ("Conv2D", "DepthwiseConv2D"):
            weights = encoder.get_layer(name).get_weights()
            kh, kw = lc["kernel_size"]
            sh, sw = lc["strides"]
            if tuple(lc.get("dilation_rate", (1, 1))) != (1, 1) or lc.get("data_format", "channels_last") != "channels_last":
                raise ValueError(f"layer {name}: only undilated channels_last convolutions are supported")
            if cls == "Conv2D":
                if lc.get("groups", 1) != 1:
                    raise ValueError(f"layer {name}: grouped Conv2D not supported")
                kernel = np.transpose(weights[0], (3, 2, 0, 1))  # HWIO -> OIHW
                group = 1
            else:
                if lc.get("depth_multiplier", 1) != 1:
                    raise ValueError(f"layer {name}: depth_multiplier != 1 not supported")
                kernel = np.transpose(weights[0], (2, 3, 0, 1))  # HWC1 -> C1HW
                group = c
            if lc["padding"] == "same":
                (pt, pb), (pl, pr) = _same_pads(h, kh, sh), _same_pads(w, kw, sw)
            elif lc["padding"] == "valid":
                pt = pb = pl = pr = 0
            else:
                raise ValueError(f"layer {name}: padding {lc['padding']} not supported")
            inits.append(_tensor(f"{name}/kernel", kernel.astype(np.float32)))
            conv_in = [ins[0], f"{name}/kernel"]
            if lc.get("use_bias", True):
                inits.append(_tensor(f"{name}/bias", weights[1].astype(np.float32)))
                conv_in.append(f"{name}/bias")
            nodes.append(_node("Conv", conv_in, [name], name, [
                _attr_ints("kernel_shape", [kh, kw]), _attr_ints("strides", [sh, sw]),
                _attr_ints("pads", [pt, pl, pb, pr]), _attr_ints("dilations", [1, 1]), _attr_int("group", group)]))
            c = int(kernel.shape[0])
            h, w = (h + pt + pb - kh) // sh + 1, (w + pl + pr - kw) // sw + 1
        elif cls == "MaxPooling2D":
            (ph, pw), (sh, sw) = lc["pool_size"], lc["strides"]
            if lc["padding"] != "valid":
                raise ValueError(f"layer {name}: max pooling with padding {lc['padding']} is not supported (only valid)")
            nodes.append(_node("MaxPool", ins[:1], [name], name, [_attr_ints("kernel_shape", [ph, pw]),
                                                                   _attr_ints("strides", [sh, sw])]))
            h, w = (h - ph) // sh + 1, (w - pw) // sw + 1
        elif cls == "Add":
            if len(ins) != 2:
                raise ValueError(f"layer {name}: Add of {len(ins)} inputs not supported")
            nodes.append(_node("Add", ins, [name], name))
        elif cls == "ReLU" or (cls == "Activation" and lc["activation"] == "relu"):
            if cls == "ReLU" and (lc.get("max_value") is not None or float(lc.get("negative_slope", 0)) != 0
                                  or float(lc.get("threshold", 0)) != 0):
                raise ValueError(f"layer {name}: only a plain ReLU is supported")
            nodes.append(_node("Relu", ins[:1], [name], name))
        elif cls == "Flatten":
            if name != out_name:
                raise ValueError(f"layer {name}: Flatten is only supported as the output")
            nodes.append(_node("Transpose", ins[:1], [f"{name}__nhwc"], f"{name}__to_nhwc", [_attr_ints("perm", [0, 2, 3, 1])]))
            inits.append(_tensor(f"{name}__shape", np.array([1, c * h * w], dtype=np.int64)))
            nodes.append(_node("Reshape", [f"{name}__nhwc", f"{name}__shape"], ["embedding"], name))
            c, h, w = c * h * w, 1, 1
        else:
            raise ValueError(f"layer {name}: {cls} is not supported by the ONNX export")
        shapes[name] = (c, h, w)

    if layers[-1]["class_name"] != "Flatten" or layers[-1]["name"] != out_name:
        raise ValueError("encoder must end in a Flatten (the embedding)")
    dim = shapes[out_name][0]
    if dim != int(encoder.output_shape[-1]):
        raise ValueError(f"ONNX embedding size {dim} != Keras {encoder.output_shape[-1]}")
    graph = (b"".join(_bytes(1, n) for n in nodes) + _str(2, "blazegaze_encoder")
             + b"".join(_bytes(5, t) for t in inits)
             + _bytes(11, _value_info(in_name, [1, h0, w0, c0] if input_layout == "nhwc" else [1, c0, h0, w0])) + _bytes(12, _value_info("embedding", [1, dim])))
    return (_int(1, IR_VERSION) + _str(2, "webeyetrack.training.blazegaze.onnx_export") + _str(3, "1")
            + _bytes(7, graph) + _bytes(8, _str(1, "") + _int(2, OPSET)))


def save_onnx(encoder, path: str | Path, input_layout: str = "nchw") -> Path:
    """Write :func:`encoder_to_onnx` to ``path``; returns it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(encoder_to_onnx(encoder, input_layout))
    return path


#: where the ONNX encoder lives in an export directory (model card ``files.encoder_onnx``)
ONNX_ENCODER = "encoder/model.onnx"


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    mdir = Path(argv[0] if argv else "models_tfjs/blazegaze")
    from . import keras_modules

    _, keras = keras_modules()
    encoder = keras.models.load_model(str(mdir / "keras" / "encoder.h5"), compile=False)
    out = save_onnx(encoder, mdir / ONNX_ENCODER)
    card_path = mdir / "model_card.json"
    if card_path.exists():
        card = json.loads(card_path.read_text())
        if card.get("files", {}).get("encoder_onnx") != ONNX_ENCODER:
            card["files"]["encoder_onnx"] = ONNX_ENCODER
            card_path.write_text(json.dumps(card, indent=2))
    print(f"wrote {out} ({out.stat().st_size} bytes, {struct.calcsize('f') * encoder.count_params()} weight bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
