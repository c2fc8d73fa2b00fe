"""The TF.js -> ONNX conversion of the attention mesh (webeyetrack/landmark_onnx.py).

A small TF.js graph model with the two ops the conversion writes out (``_FusedConv2D`` with
BiasAdd + Prelu, a bare ``Prelu``) and float16-quantised weights is converted and evaluated with
ONNX's reference evaluator against NumPy. The shipped mesh itself is compared with the TF.js model
on the golden images by ``web/test/unit/landmarks_cpu.test.js``."""

from __future__ import annotations

import base64
import json

import numpy as np
import pytest

from webeyetrack import landmark_models, landmark_onnx

onnx = pytest.importorskip("onnx")
from onnx.reference import ReferenceEvaluator  # noqa: E402


def _b64(s: str) -> str:
    return base64.b64encode(s.encode()).decode()


def _tiny_model(tmp_path, w, b, a1, a2):
    """input x [-1, 5, 5, 2] -> conv 3x3 SAME (+bias, prelu a1) -> + x (a residual, as in the mesh's
    blocks) -> prelu a2 -> output."""
    f32 = {"type": "DT_FLOAT"}
    nodes = [
        {"name": "x", "op": "Placeholder", "attr": {"shape": {"shape": {"dim": [{"size": "-1"}, {"size": "5"}, {"size": "5"}, {"size": "2"}]}}, "dtype": f32}},
        {"name": "w", "op": "Const", "attr": {"dtype": f32, "value": {"tensor": {"dtype": "DT_FLOAT"}}}},
        {"name": "b", "op": "Const", "attr": {"dtype": f32, "value": {"tensor": {"dtype": "DT_FLOAT"}}}},
        {"name": "a1", "op": "Const", "attr": {"dtype": f32, "value": {"tensor": {"dtype": "DT_FLOAT"}}}},
        {"name": "a2", "op": "Const", "attr": {"dtype": f32, "value": {"tensor": {"dtype": "DT_FLOAT"}}}},
        {"name": "conv", "op": "_FusedConv2D", "input": ["x", "w", "b", "a1"], "attr": {
            "T": f32, "strides": {"list": {"i": ["1", "1", "1", "1"]}}, "padding": {"s": _b64("SAME")},
            "data_format": {"s": _b64("NHWC")}, "dilations": {"list": {"i": ["1", "1", "1", "1"]}},
            "num_args": {"i": "2"}, "fused_ops": {"list": {"s": [_b64("BiasAdd"), _b64("Prelu")]}}, "epsilon": {"f": 0}}},
        {"name": "add", "op": "AddV2", "input": ["conv", "x"], "attr": {"T": f32}},
        {"name": "out", "op": "Prelu", "input": ["add", "a2"]},
        {"name": "Identity", "op": "Identity", "input": ["out"], "attr": {"T": f32}},
    ]
    weights = [("w", w, True), ("b", b, False), ("a1", a1, True), ("a2", a2, False)]
    specs, data = [], b""
    for name, v, half in weights:
        spec = {"name": name, "shape": list(v.shape), "dtype": "float32"}
        if half:
            spec["quantization"] = {"dtype": "float16", "original_dtype": "float32"}
            data += v.astype(np.float16).tobytes()
        else:
            data += v.astype(np.float32).tobytes()
        specs.append(spec)
    (tmp_path / "tiny.bin").write_bytes(data)
    model = {
        "format": "graph-model", "modelTopology": {"node": nodes, "library": {}, "versions": {}},
        "signature": {"inputs": {"x": {"name": "x:0"}}, "outputs": {"y": {"name": "Identity:0"}}},
        "weightsManifest": [{"paths": ["tiny.bin"], "weights": specs}],
    }
    path = tmp_path / "tiny.json"
    path.write_text(json.dumps(model))
    return path


def _prelu(x, a):
    return np.where(x > 0, x, a * x)


def test_the_written_out_ops_convert_to_onnx_with_the_same_function(tmp_path):
    rng = np.random.default_rng(3)
    w = rng.normal(size=(3, 3, 2, 2)).astype(np.float16).astype(np.float32)  # exact in float16
    b = rng.normal(size=2).astype(np.float32)
    a1 = np.array([0.1, 0.3], np.float16).astype(np.float32)
    a2 = np.array([-0.5, 1.5], np.float32)
    src = _tiny_model(tmp_path, w, b, a1, a2)
    summary = landmark_onnx.convert_tfjs_graph(src, tmp_path / "tiny.onnx")
    assert summary["prelu_folded"] == 2 and summary["inputs"] == ["x:0"] and summary["outputs"] == ["Identity:0"]
    model = onnx.load(tmp_path / "tiny.onnx")
    ops = [n.op_type for n in model.graph.node]
    assert ops.count("PRelu") == 2 and "Relu" not in ops and "Neg" not in ops, ops

    x = rng.normal(size=(1, 5, 5, 2)).astype(np.float32)
    padded = np.pad(x, ((0, 0), (1, 1), (1, 1), (0, 0)))
    conv = np.zeros((1, 5, 5, 2), np.float32)
    for i in range(5):
        for j in range(5):
            conv[0, i, j] = np.tensordot(padded[0, i:i + 3, j:j + 3], w, axes=([0, 1, 2], [0, 1, 2]))
    want = _prelu(_prelu(conv + b, a1) + x, a2)
    (got,) = ReferenceEvaluator(model).run(None, {"x:0": x})
    assert got.shape == (1, 5, 5, 2)
    np.testing.assert_allclose(got, want, atol=1e-5)


def test_unsupported_ops_and_broken_weights_are_clear_errors(tmp_path):
    src = _tiny_model(tmp_path, np.zeros((3, 3, 2, 2), np.float32), np.zeros(2, np.float32),
                      np.zeros(2, np.float32), np.zeros(2, np.float32))
    doc = json.loads(src.read_text())
    doc["modelTopology"]["node"][5]["attr"]["fused_ops"]["list"]["s"] = [_b64("BiasAdd"), _b64("Relu6")]
    src.write_text(json.dumps(doc))
    with pytest.raises(landmark_onnx.LandmarkOnnxError, match="fused_ops"):
        landmark_onnx.convert_tfjs_graph(src, tmp_path / "bad.onnx")
    (tmp_path / "tiny.bin").write_bytes(b"\0" * 8)
    with pytest.raises(landmark_onnx.LandmarkOnnxError, match="weight file has 8 bytes"):
        landmark_onnx.convert_tfjs_graph(src, tmp_path / "bad.onnx")
    assert not (tmp_path / "bad.onnx").exists()


def test_ensure_mesh_onnx_converts_once_per_source(tmp_path, monkeypatch):
    w = np.ones((3, 3, 2, 2), np.float32)
    src = _tiny_model(tmp_path, w, np.ones(2, np.float32), np.ones(2, np.float32), np.ones(2, np.float32))
    monkeypatch.setitem(landmark_models.MODELS, "mesh", (src.name, "tiny.bin"))
    out = landmark_models.ensure_mesh_onnx(tmp_path)
    assert out.name == landmark_models.MESH_ONNX_FILE and out.is_file()
    record = json.loads((tmp_path / landmark_models.MESH_ONNX_RECORD).read_text())
    assert record["from"] == src.name and record["opset"] == landmark_onnx.OPSET
    monkeypatch.setattr(landmark_onnx, "convert_tfjs_graph", lambda *a: pytest.fail("converted again"))
    assert landmark_models.ensure_mesh_onnx(tmp_path) == out
    with pytest.raises(landmark_models.LandmarkModelError, match="missing"):
        landmark_models.ensure_mesh_onnx(tmp_path / "nowhere")


def test_the_shipped_install_has_the_onnx_mesh():
    """`webeyetrack build-assets` (scripts/install.sh) writes the mesh the browser's default runtime loads."""
    path = landmark_models.LANDMARK_MODELS_DIR / landmark_models.MESH_ONNX_FILE
    assert path.is_file(), f"{path} missing: run webeyetrack build-assets"
    record = json.loads((landmark_models.LANDMARK_MODELS_DIR / landmark_models.MESH_ONNX_RECORD).read_text())
    assert record["outputs"] == [o["name"] for o in json.loads((landmark_models.LANDMARK_MODELS_DIR / landmark_models.MODELS["mesh"][0]).read_text())["signature"]["outputs"].values()]


def test_float16_storage_is_exact_and_halves_the_weights():
    from onnx import TensorProto, helper, numpy_helper

    rng = np.random.default_rng(5)
    exact = rng.normal(size=(10, 10)).astype(np.float16).astype(np.float32)  # float16 holds it exactly
    inexact = (rng.normal(size=(10, 10)) * 1e-3 + 1.0).astype(np.float32)  # it does not
    graph = helper.make_graph(
        [helper.make_node("MatMul", ["x", "a"], ["xa"]), helper.make_node("MatMul", ["xa", "b"], ["y"])],
        "g", [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, 10])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1, 10])],
        [numpy_helper.from_array(exact, "a"), numpy_helper.from_array(inexact, "b")],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    x = rng.normal(size=(1, 10)).astype(np.float32)
    (before,) = ReferenceEvaluator(model).run(None, {"x": x})
    saved = landmark_onnx.store_float16(model)
    onnx.checker.check_model(model)
    assert saved == exact.size * 2
    kinds = {i.name: i.data_type for i in model.graph.initializer}
    assert kinds == {"a/float16": TensorProto.FLOAT16, "b": TensorProto.FLOAT}
    assert [n.op_type for n in model.graph.node] == ["Cast", "MatMul", "MatMul"]
    (after,) = ReferenceEvaluator(model).run(None, {"x": x})
    np.testing.assert_array_equal(after, before)
