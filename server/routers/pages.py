"""HTML pages of the study: the participant flow (``/study/``) and the researcher dashboard
(``/study/researcher``). Their scripts are ES modules under ``/static/study/``."""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import FileResponse, JSONResponse, RedirectResponse
from webeyetrack.server.security import NOT_ISOLATED_HEADERS

from webeyetrack import paths

router = APIRouter(include_in_schema=False)
STUDY_PAGES = paths.WEB_PUBLIC / "study"

#: Pages load only our own scripts and talk only to our own API; stimuli given as URLs may be images
#: from elsewhere (img-src), the webcam stream stays in the page (mediastream:/blob:).
#: 'unsafe-eval' is needed by the tracker's dependencies (WebEyeTrack.create fails without it:
#: "Evaluating a string as JavaScript violates ... script-src"); scripts still come only from 'self'.
CSP = ("default-src 'self'; script-src 'self' 'wasm-unsafe-eval' 'unsafe-eval'; worker-src 'self' blob:; connect-src 'self' blob: data:; "
       "img-src 'self' data: blob: https: http:; media-src 'self' blob: mediastream:; "
       "style-src 'self' 'unsafe-inline'; frame-src https: http:; frame-ancestors 'none'; base-uri 'none'; "
       "form-action 'self'")
HEADERS = {"Content-Security-Policy": CSP, "Cache-Control": "no-store", "Referrer-Policy": "no-referrer",
           "Permissions-Policy": "camera=(self), microphone=()"}


def _page(name: str, headers: dict[str, str] = HEADERS):
    page = STUDY_PAGES / name
    if not page.exists():
        return JSONResponse({"detail": f"study page missing: {page}"}, 404)
    return FileResponse(page, media_type="text/html", headers=headers)


def _participant_headers(request: Request) -> dict[str, str]:
    """The participant page's headers. Under ``cross_origin_isolation: auto`` it is isolated only when
    it asks (``?isolate=1``): it does so, by reloading itself, for a study whose stimuli all come from
    this server (``PublicStudy.isolated_page``), since COEP would block a URL stimulus from elsewhere.
    Otherwise it sends :data:`NOT_ISOLATED_HEADERS`, which the middleware leaves as they are."""
    if request.app.state.settings.cross_origin_isolation == "auto" and request.query_params.get("isolate") != "1":
        return {**HEADERS, **NOT_ISOLATED_HEADERS}
    return HEADERS


@router.api_route("/study", methods=["GET", "HEAD"])
def study_redirect():
    return RedirectResponse("/study/")


@router.api_route("/study/", methods=["GET", "HEAD"])
def participant_page(request: Request):
    return _page("participant.html", _participant_headers(request))


@router.api_route("/study/researcher", methods=["GET", "HEAD"])
def researcher_page():
    return _page("researcher.html")


@router.api_route("/static/study/{name}.html", methods=["GET", "HEAD"])
def study_page_as_static(name: str, request: Request):
    """The same pages under their static URL keep their CSP (the static mount would serve them bare)."""
    if name not in {p.stem for p in STUDY_PAGES.glob("*.html")}:
        return JSONResponse({"detail": "Not Found"}, 404)
    return _page(f"{name}.html", _participant_headers(request) if name == "participant" else HEADERS)
