"""Static files the browser loads, all served by us from what the project installs.

URL layout (every browser asset comes from here; nothing is fetched from a CDN):

====================================  ==================================================
``/``                                 the demo app (``web/public/index.html``)
``/static/...``                       ``web/dist`` (esbuild bundle) then ``web/public``
``/vendor/face_mesh/...``             npm ``@mediapipe/face_mesh`` (wasm, models, loader)
``/vendor/tasks-vision/...``          npm ``@mediapipe/tasks-vision/wasm`` (optional FaceLandmarker)
``/vendor/tfjs/...``                  npm ``@tensorflow/tfjs/dist``
``/vendor/tfjs-backend-wasm/...``     npm ``@tensorflow/tfjs-backend-wasm/dist`` (.wasm binaries)
``/vendor/onnxruntime-web/...``       npm ``onnxruntime-web/dist`` (optional BlazeGaze encoder runtime)
``/vendor/jspsych/...``               npm ``jspsych`` (``dist/index.browser.js``, ``css/jspsych.css``)
``/vendor/@jspsych/...``              npm ``@jspsych/*`` plugins and extensions (``<name>/dist/index.browser.js``)
``/examples/...``                     ``web/public/examples`` (the jsPsych and WebGazer examples; directory index)
``/models/...``                       ``models_tfjs/`` (BlazeGaze TF.js LayersModel + model card)
``/assets/...``                       ``webeyetrack/assets`` (canonical face, generated at build)
====================================  ==================================================
"""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles

from webeyetrack import paths

VENDOR_DIRS: dict[str, Path] = {
    "face_mesh": paths.NODE_MODULES / "@mediapipe" / "face_mesh",
    "tasks-vision": paths.NODE_MODULES / "@mediapipe" / "tasks-vision" / "wasm",
    "tfjs": paths.NODE_MODULES / "@tensorflow" / "tfjs" / "dist",
    "tfjs-backend-wasm": paths.NODE_MODULES / "@tensorflow" / "tfjs-backend-wasm" / "dist",
    "onnxruntime-web": paths.NODE_MODULES / "onnxruntime-web" / "dist",
    "jspsych": paths.NODE_MODULES / "jspsych",
    "@jspsych": paths.NODE_MODULES / "@jspsych",
}


class _LayeredStatic(StaticFiles):
    """StaticFiles over several directories, first match wins (dist before public).

    Directories are looked up at request time, so one that appears after start-up (a model
    exported, assets rebuilt) is served without a restart, and a missing one answers 404 rather
    than Starlette's 500 ("directory does not exist").
    """

    def __init__(self, directories: list[Path], html: bool = False):
        super().__init__(directory=None, check_dir=False, html=html)
        self._candidates = list(directories)

    @property
    def all_directories(self) -> list[Path]:  # type: ignore[override]
        return [d for d in self._candidates if d.is_dir()]

    @all_directories.setter
    def all_directories(self, value) -> None:  # StaticFiles.__init__ assigns it
        pass

    async def check_config(self) -> None:
        return None


def mount_static(app: FastAPI) -> None:
    """Mount every browser asset directory that exists; missing ones answer 404, not 500."""
    app.mount("/static", _LayeredStatic([paths.WEB_DIST, paths.WEB_PUBLIC]), name="static")
    for name, directory in VENDOR_DIRS.items():
        app.mount(f"/vendor/{name}", _LayeredStatic([directory]), name=f"vendor-{name}")
    app.mount("/models", _LayeredStatic([paths.MODELS_TFJS]), name="models")
    app.mount("/assets", _LayeredStatic([paths.ASSETS_DIR]), name="assets")
    app.mount("/examples", _LayeredStatic([paths.WEB_PUBLIC / "examples"], html=True), name="examples")

    @app.get("/", include_in_schema=False)
    def index():
        page = paths.WEB_PUBLIC / "index.html"
        if not page.exists():
            return JSONResponse({"detail": "web app not built (web/public/index.html missing)"}, 404)
        return FileResponse(page, media_type="text/html")
