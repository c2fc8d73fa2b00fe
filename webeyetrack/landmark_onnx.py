"""The attention face mesh as an ONNX model, for onnxruntime-web (the CPU landmark path's fast runtime).

    .venv/bin/python -m webeyetrack.landmark_onnx      (``webeyetrack build-assets`` runs it)

Why: on TF.js's wasm backend the attention mesh dispatches about 890 kernels per frame; the
convolutions take about 11 ms and the rest is TF.js's per-kernel overhead (10-16 us each) on the
hundreds of small ops of the attention subgraphs (issue #12). onnxruntime-web runs the same graph
in one wasm call with negligible per-node overhead: 13.8 against 24.3 ms median per frame in Node,
one thread, interleaved runs on this 2-core machine (``docs/tracker/landmarks_onnx.md``).

How: the TF.js graph model that ``landmark_models.fetch_landmark_models`` extracted
(``facemesh-attention.json`` + ``.bin``, float16 weights) is rebuilt as a TensorFlow GraphDef with
a fixed batch of 1. Two of its ops are TF.js / grappler ops that TensorFlow and tf2onnx do not
take as they are, so they are written out in standard ops with the same function:

* ``Prelu(x, a)`` (TF.js: x if x > 0 else a * x) as ``Relu(x) - a * Relu(-x)``;
* ``_FusedConv2D`` with ``fused_ops`` [BiasAdd] or [BiasAdd, Prelu] as ``Conv2D`` + ``BiasAdd``
  (+ that Prelu).

``tf2onnx`` (the ecosystem's converter) then writes ONNX opset 13, and one pass folds the written-out
Prelu back into ONNX's ``PRelu`` (four full-size passes become one), and the weights are stored as
float16 where that is exact (``store_float16``: half the file, the same values at run time). Inputs and outputs keep the
TF.js names with ``:0`` (``input_1:0``, ``Identity_4:0``, ...), input NHWC [1, 192, 192, 3] in
[0, 1] like the TF.js model. The result equals the TF.js model within float tolerance
(``web/test/unit/landmarks_onnx.test.js``; the landmark parity bounds against Python's FaceMesh
hold on both runtimes, ``web/test/unit/landmarks_cpu.test.js``).
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

OPSET = 13
#: bumped whenever the conversion's output changes, so that build-assets converts again
CONVERTER_VERSION = 2
INPUT_NAME = "input_1"
#: TF.js weight quantisations we can read (``weightsManifest[].weights[].quantization.dtype``)
_QUANT = {"float16": np.float16, "uint8": np.uint8, "uint16": np.uint16}
_DTYPES = {"float32": np.float32, "int32": np.int32, "bool": np.bool_}


class LandmarkOnnxError(RuntimeError):
    """The TF.js mesh could not be converted to ONNX."""


def read_tfjs_weights(manifest: list[dict], data: bytes) -> dict[str, np.ndarray]:
    """The weights of a TF.js model (``weightsManifest`` + the concatenated shards), dequantised."""
    out: dict[str, np.ndarray] = {}
    offset = 0
    for group in manifest:
        for w in group["weights"]:
            shape = [int(s) for s in w["shape"]]
            n = int(np.prod(shape)) if shape else 1
            q = w.get("quantization")
            itemsize = np.dtype(_QUANT[q["dtype"]] if q and q["dtype"] in _QUANT else _DTYPES.get(w["dtype"], np.float32)).itemsize
            if offset + n * itemsize > len(data):
                raise LandmarkOnnxError(f"weight {w['name']} reads past the end: the weight file has {len(data)} bytes")
            if q:
                if q["dtype"] not in _QUANT:
                    raise LandmarkOnnxError(f"weight {w['name']}: unsupported quantization {q['dtype']}")
                raw = np.frombuffer(data, _QUANT[q["dtype"]], n, offset)
                value = raw.astype(np.float32) if q["dtype"] == "float16" else raw.astype(np.float32) * q["scale"] + q["min"]
            else:
                if w["dtype"] not in _DTYPES:
                    raise LandmarkOnnxError(f"weight {w['name']}: unsupported dtype {w['dtype']}")
                raw = np.frombuffer(data, _DTYPES[w["dtype"]], n, offset)
                value = raw
            offset += raw.nbytes
            out[w["name"]] = value.reshape(shape).astype(_DTYPES.get(w["dtype"], np.float32))
    if offset != len(data):
        raise LandmarkOnnxError(f"the weights manifest describes {offset} bytes, the weight file has {len(data)} bytes")
    return out


def tfjs_to_graphdef(model: dict, weights: dict[str, np.ndarray], batch: int = 1):
    """A TensorFlow GraphDef with the function of a TF.js graph model (``model.json``'s dict).

    Placeholders get ``batch`` as their first dimension; Prelu and _FusedConv2D are written out in
    standard ops (module docstring). Any other op is kept as it is (TensorFlow's own ops)."""
    import tensorflow as tf
    from google.protobuf import json_format
    from tensorflow.core.framework import graph_pb2, node_def_pb2

    float_t = tf.float32.as_datatype_enum

    def node(name: str, op: str, inputs: list[str]):
        n = node_def_pb2.NodeDef(name=name, op=op, input=inputs)
        n.attr["T"].type = float_t
        return n

    def prelu(name: str, x: str, alpha: str):
        # prelu(x) = max(x, 0) + a * min(x, 0) = relu(x) - a * relu(-x)
        return [
            node(f"{name}/pos", "Relu", [x]),
            node(f"{name}/negx", "Neg", [x]),
            node(f"{name}/negr", "Relu", [f"{name}/negx"]),
            node(f"{name}/aneg", "Mul", [alpha, f"{name}/negr"]),
            node(name, "Sub", [f"{name}/pos", f"{name}/aneg"]),
        ]

    gd = graph_pb2.GraphDef()
    for spec in model["modelTopology"]["node"]:
        d = {k: v for k, v in spec.items() if k != "device"}
        if d["op"] == "Const":
            if d["name"] not in weights:
                raise LandmarkOnnxError(f"constant {d['name']} has no weight")
            value = weights[d["name"]]
            c = node_def_pb2.NodeDef(name=d["name"], op="Const")
            c.attr["value"].tensor.CopyFrom(tf.make_tensor_proto(value))
            c.attr["dtype"].type = tf.as_dtype(value.dtype).as_datatype_enum
            gd.node.append(c)
            continue
        nd = json_format.ParseDict(d, node_def_pb2.NodeDef())
        if nd.op == "Placeholder":
            dims = nd.attr["shape"].shape.dim
            if dims and dims[0].size == -1:
                dims[0].size = batch
            gd.node.append(nd)
        elif nd.op == "Prelu":
            gd.node.extend(prelu(nd.name, nd.input[0], nd.input[1]))
        elif nd.op == "_FusedConv2D":
            ops = [o.decode() for o in nd.attr["fused_ops"].list.s]
            if ops not in (["BiasAdd"], ["BiasAdd", "Prelu"]):
                raise LandmarkOnnxError(f"{nd.name}: _FusedConv2D with fused_ops {ops} is not supported")
            x, w, b = nd.input[0], nd.input[1], nd.input[2]
            conv = node_def_pb2.NodeDef(name=f"{nd.name}/conv", op="Conv2D", input=[x, w])
            for k in ("strides", "padding", "dilations", "data_format", "T", "explicit_paddings"):
                if k in nd.attr:
                    conv.attr[k].CopyFrom(nd.attr[k])
            biased = nd.name if ops == ["BiasAdd"] else f"{nd.name}/bias"
            gd.node.extend([conv, node(biased, "BiasAdd", [conv.name, b])])
            if ops == ["BiasAdd", "Prelu"]:
                gd.node.extend(prelu(nd.name, biased, nd.input[3]))
        elif nd.op.startswith("_"):
            raise LandmarkOnnxError(f"{nd.name}: op {nd.op} is not supported")
        else:
            gd.node.append(nd)
    gd.versions.producer = 1808
    return gd


def fold_prelu(onnx_model) -> int:
    """Replace ``Relu(x) - a * Relu(-x)`` (``a`` a constant) by ``PRelu(x, a)`` in place; returns
    how many were folded. Nodes left without readers are removed."""
    g = onnx_model.graph
    from onnx import helper

    producer = {o: n for n in g.node for o in n.output}
    consts = {i.name for i in g.initializer} | {n.output[0] for n in g.node if n.op_type == "Constant"}
    replaced: dict[int, Any] = {}
    for n in g.node:
        if n.op_type != "Sub":
            continue
        pos, mul = producer.get(n.input[0]), producer.get(n.input[1])
        if pos is None or mul is None or pos.op_type != "Relu" or mul.op_type != "Mul":
            continue
        alpha = [i for i in mul.input if i in consts]
        rest = [i for i in mul.input if i not in consts]
        if len(alpha) != 1 or len(rest) != 1:
            continue
        negr = producer.get(rest[0])
        negx = producer.get(negr.input[0]) if negr is not None and negr.op_type == "Relu" else None
        if negx is None or negx.op_type != "Neg" or negx.input[0] != pos.input[0]:
            continue
        replaced[id(n)] = helper.make_node("PRelu", [pos.input[0], alpha[0]], [n.output[0]], name=f"{n.name}/prelu")
    nodes = [replaced.get(id(n), n) for n in g.node]
    outputs = {o.name for o in g.output}
    while True:  # drop what nothing reads any more
        read = {i for n in nodes for i in n.input} | outputs
        keep = [n for n in nodes if any(o in read for o in n.output)]
        if len(keep) == len(nodes):
            break
        nodes = keep
    del g.node[:]
    g.node.extend(nodes)
    return len(replaced)


def store_float16(onnx_model, min_values: int = 64) -> int:
    """Store each float32 initializer of at least ``min_values`` values as float16 followed by a
    ``Cast`` back to float32, where float16 holds it exactly, in place; returns the bytes saved.

    The TF.js mesh ships float16 weights, so nearly all of them round-trip exactly. The function is
    unchanged: onnxruntime folds each Cast of a constant when it loads the model, so it runs on
    the same float32 values as before, and the file is half as large."""
    from onnx import TensorProto, helper, numpy_helper

    g = onnx_model.graph
    casts, saved = [], 0
    for init in g.initializer:
        if init.data_type != TensorProto.FLOAT:
            continue
        value = numpy_helper.to_array(init)
        if value.size < min_values:
            continue
        half = value.astype(np.float16)
        if not np.array_equal(half.astype(np.float32), value):
            continue
        name = init.name
        init.CopyFrom(numpy_helper.from_array(half, f"{name}/float16"))
        casts.append(helper.make_node("Cast", [init.name], [name], name=f"{name}/to_float32", to=TensorProto.FLOAT))
        saved += value.nbytes - half.nbytes
    nodes = casts + list(g.node)
    del g.node[:]
    g.node.extend(nodes)
    return saved


def _weight_bytes(json_path: Path, model: dict) -> bytes:
    """The weight shards a TF.js ``model.json`` names, concatenated in manifest order."""
    return b"".join((json_path.parent / p).read_bytes() for g in model["weightsManifest"] for p in g["paths"])


def source_sha256(json_path: Path) -> str:
    """SHA-256 of a TF.js model: its ``model.json`` followed by its weight shards (what the
    conversion record names, so that a changed source is converted again)."""
    json_path = Path(json_path)
    raw = json_path.read_bytes()
    return hashlib.sha256(raw + _weight_bytes(json_path, json.loads(raw))).hexdigest()


def convert_tfjs_graph(json_path: Path, out_path: Path) -> dict:
    """Convert the TF.js graph model at ``json_path`` (its weights beside it) to ONNX at
    ``out_path``; returns a summary (node counts, versions) for the provenance file."""
    import onnx
    import tf2onnx

    json_path = Path(json_path)
    model = json.loads(json_path.read_text())
    data = _weight_bytes(json_path, model)
    weights = read_tfjs_weights(model["weightsManifest"], data)
    gd = tfjs_to_graphdef(model, weights)
    outputs = [o["name"] for o in model["signature"]["outputs"].values()]
    inputs = [i["name"] for i in model["signature"]["inputs"].values()]
    proto, _ = tf2onnx.convert.from_graph_def(gd, input_names=inputs, output_names=outputs, opset=OPSET)
    folded = fold_prelu(proto)
    saved = store_float16(proto)
    onnx.checker.check_model(proto)
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    tmp = out_path.with_suffix(".onnx.tmp")
    tmp.write_bytes(proto.SerializeToString())
    tmp.replace(out_path)
    return {
        "file": out_path.name,
        "from": json_path.name,
        "source_sha256": hashlib.sha256(json_path.read_bytes() + data).hexdigest(),
        "converter_version": CONVERTER_VERSION,
        "tf2onnx": tf2onnx.__version__,
        "opset": OPSET,
        "nodes": len(proto.graph.node),
        "prelu_folded": folded,
        "float16_bytes_saved": saved,
        "inputs": inputs,
        "outputs": outputs,
    }


def main(argv: list[str] | None = None) -> int:
    from webeyetrack.landmark_models import LANDMARK_MODELS_DIR, MESH_ONNX_FILE, MODELS

    args = sys.argv[1:] if argv is None else argv
    src = Path(args[0]) if args else LANDMARK_MODELS_DIR / MODELS["mesh"][0]
    out = Path(args[1]) if len(args) > 1 else src.parent / MESH_ONNX_FILE
    print(json.dumps(convert_tfjs_graph(src, out), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
