"""FastAPI application factory for ``webeyetrack serve``."""

from __future__ import annotations

from fastapi import FastAPI

from webeyetrack import __version__
from webeyetrack.server.static_assets import mount_static


def create_app() -> FastAPI:
    app = FastAPI(title="WebEyeTrack", version=__version__)

    @app.get("/api/health", tags=["meta"])
    def health() -> dict:
        return {"status": "ok", "version": __version__}

    mount_static(app)
    return app
