"""FastAPI application factory for ``webeyetrack serve``.

``create_app()`` reads :class:`Settings` from the environment, opens the database (SQLite in the
data directory, or ``DATABASE_URL``), applies the Alembic migrations, and mounts the API routers,
the study pages and the static assets (``static_assets.mount_static``).
"""

from __future__ import annotations

import asyncio
import logging
from contextlib import asynccontextmanager, suppress

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import JSONResponse
from webeyetrack.server import migrate
from webeyetrack.server.api_docs import mount_docs
from webeyetrack.server.db import database_from_settings
from webeyetrack.server.ingest import GroupWriter
from webeyetrack.server.recordings import purge_expired
from webeyetrack.server.routers import (
    dashboard,
    pages,
    participant,
    recordings,
    researchers,
    sessions,
    studies,
)
from webeyetrack.server.security import BodySizeLimit, SecurityHeaders, SessionCache, make_rate_limiter
from webeyetrack.server.settings import Settings
from webeyetrack.server.static_assets import mount_static

from webeyetrack import __version__

log = logging.getLogger("webeyetrack.server")

DESCRIPTION = """Study server: researchers create studies and participant links; participants' browsers
upload gaze samples and markers; researchers get quality reports and exports. Images and video never
leave the participant's device, except in a study's consented recording mode (off by default; its own
consent text, docs/study/recording.md).

Auth: `Authorization: Bearer wet_r_...` (researcher, from `webeyetrack admin create-researcher`) or
`Bearer wet_s_...` (a participant session, returned by `POST /api/participant/sessions`)."""


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings()
    db = database_from_settings(settings)
    if settings.run_migrations:
        migrate.upgrade(db.engine)
    log.info("database: %s", db.engine.url.render_as_string(hide_password=True))

    async def retention():
        """Recording retention (each study's ``retention_days``): at start-up, then every interval."""
        while True:
            try:
                await asyncio.to_thread(purge_expired, db, settings.data_dir)
            except Exception:  # pragma: no cover - logged; the next run tries again
                log.exception("recording retention run failed")
            await asyncio.sleep(settings.recording_purge_interval_s)

    @asynccontextmanager
    async def lifespan(_app: FastAPI):
        purger = asyncio.create_task(retention())
        yield
        purger.cancel()
        with suppress(asyncio.CancelledError):
            await purger
        app.state.ingest_writer.close()
        db.dispose()

    app = FastAPI(title="WebEyeTrack", version=__version__, description=DESCRIPTION, lifespan=lifespan,
                  docs_url=None, redoc_url=None)  # /docs is ours (api_docs.py): nothing from a CDN
    app.state.settings = settings
    app.state.db = db
    app.state.session_cache = SessionCache()
    app.state.ingest_writer = GroupWriter(db)
    app.state.ingest_limiter = make_rate_limiter(settings, db, "ingest", settings.ingest_rate_per_s,
                                                 settings.ingest_burst)
    app.state.link_limiter = make_rate_limiter(settings, db, "link", settings.session_create_per_min / 60.0,
                                               settings.session_create_burst)

    @app.get("/api/health", tags=["meta"])
    def health() -> dict:
        return {"status": "ok", "version": __version__}

    @app.exception_handler(RequestValidationError)
    async def invalid_request(_request: Request, exc: RequestValidationError):
        """422 with where and why, but without echoing the input (it may be huge, NaN or secret)."""
        errors = [{"loc": list(e.get("loc", ())), "msg": str(e.get("msg", "")), "type": str(e.get("type", ""))}
                  for e in exc.errors()[:20]]
        return JSONResponse({"detail": errors}, 422)

    @app.exception_handler(Exception)
    async def unhandled(request: Request, exc: Exception):  # pragma: no cover - logged, never leaks details
        log.exception("unhandled error on %s %s", request.method, request.url.path)
        return JSONResponse({"detail": "internal server error"}, 500)

    mount_docs(app)
    # hot path first; recordings before sessions (its /export/dataset would otherwise meet /export/{fmt})
    for r in (participant.router, recordings.participant_router, recordings.router, researchers.router,
              studies.router, sessions.router, dashboard.router, pages.router):
        app.include_router(r)
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins, allow_credentials=False,
                           allow_methods=["GET", "POST", "PUT", "PATCH", "DELETE"],
                           allow_headers=["Authorization", "Content-Type", "X-Content-Sha256"])
    app.add_middleware(BodySizeLimit, limit=settings.max_request_bytes, upload_limit=settings.max_upload_bytes,
                       path_limits=((recordings.CHUNK_PATH, settings.max_recording_chunk_bytes),
                                    (recordings.COMPLETE_PATH, settings.max_recording_complete_bytes)))
    app.add_middleware(SecurityHeaders, isolate=settings.cross_origin_isolation)
    mount_static(app)
    return app
