"""Every browser asset is served by our server from installed packages; missing ones are 404s."""

from pathlib import Path

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient
from webeyetrack.server import static_assets


@pytest.fixture()
def client(monkeypatch, tmp_path):
    monkeypatch.setattr(static_assets.paths, "MODELS_TFJS", tmp_path / "not-yet-exported")
    app = FastAPI()
    static_assets.mount_static(app)
    return TestClient(app), tmp_path / "not-yet-exported"


def test_vendor_assets_come_from_node_modules(client):
    c, _ = client
    for url in (
        "/vendor/face_mesh/face_mesh.js",
        "/vendor/face_mesh/face_mesh_solution_packed_assets.data",
        "/vendor/tfjs-backend-wasm/tfjs-backend-wasm-simd.wasm",
        "/vendor/onnxruntime-web/ort.wasm.min.mjs",
        "/vendor/onnxruntime-web/ort-wasm-simd-threaded.mjs",
        "/vendor/onnxruntime-web/ort-wasm-simd-threaded.wasm",
        "/assets/face_geometry.json",
    ):
        assert c.get(url).status_code == 200, url


def test_missing_directory_is_404_then_served_once_it_exists(client):
    c, models = client
    assert c.get("/models/blazegaze/model.json").status_code == 404
    (models / "blazegaze").mkdir(parents=True)
    (models / "blazegaze" / "model.json").write_text("{}")
    assert c.get("/models/blazegaze/model.json").json() == {}


def test_no_path_traversal(client):
    c, _ = client
    assert c.get("/vendor/face_mesh/../../../package.json").status_code == 404
    assert c.get("/static/%2e%2e/%2e%2e/pyproject.toml").status_code == 404
    assert Path(static_assets.VENDOR_DIRS["face_mesh"]).is_dir()


def test_jspsych_and_the_examples_are_served(client):
    c, _ = client
    for url in (
        "/vendor/jspsych/dist/index.browser.min.js",
        "/vendor/jspsych/css/jspsych.css",
        "/vendor/@jspsych/extension-webgazer/dist/index.browser.min.js",
        "/vendor/@jspsych/plugin-webgazer-calibrate/dist/index.browser.min.js",
        "/examples/webgazer/",
    ):
        assert c.get(url).status_code == 200, url
    assert "webgazer.js" in c.get("/examples/webgazer/").text
