"""``/docs``: the API reference as one plain HTML page rendered from the OpenAPI document.

FastAPI's default Swagger UI and ReDoc pages load their scripts from a CDN, which fails offline
and tells a third party whenever a researcher reads the docs; this page loads nothing. The full
machine-readable description stays at ``/openapi.json``.
"""

from __future__ import annotations

import html

from fastapi import FastAPI
from fastapi.responses import HTMLResponse

_STYLE = ("body{font:15px/1.4 system-ui,sans-serif;max-width:60rem;margin:2rem auto;padding:0 1rem}"
          "code{font-size:90%}td,th{text-align:left;vertical-align:top;padding:.2rem .6rem}"
          "tr:nth-child(even){background:#f4f4f4}")


def render(openapi: dict) -> str:
    """HTML: title, description, and one row per operation (method, path, summary, auth)."""
    info = openapi.get("info", {})
    rows = []
    for path, ops in openapi.get("paths", {}).items():
        for method, op in ops.items():
            auth = "Bearer" if op.get("security") else ""
            summary = op.get("summary") or ""
            desc = (op.get("description") or "").split("\n\n")[0]
            rows.append(f"<tr><td><code>{html.escape(method.upper())}</code></td><td><code>{html.escape(path)}</code>"
                        f"</td><td>{html.escape(summary)}<br><small>{html.escape(desc)}</small></td>"
                        f"<td>{auth}</td></tr>")
    return (f"<!doctype html><html lang=en><head><meta charset=utf-8><title>{html.escape(info.get('title', 'API'))}"
            f" API</title><style>{_STYLE}</style></head><body><h1>{html.escape(info.get('title', 'API'))} "
            f"{html.escape(str(info.get('version', '')))}</h1><p>{html.escape(info.get('description', ''))}</p>"
            "<p>Machine-readable: <a href=/openapi.json>/openapi.json</a> (load it into any OpenAPI tool).</p>"
            "<table><tr><th>method</th><th>path</th><th>what</th><th>auth</th></tr>" + "".join(rows) +
            "</table></body></html>")


def mount_docs(app: FastAPI) -> None:
    @app.get("/docs", include_in_schema=False)
    def docs() -> HTMLResponse:
        return HTMLResponse(render(app.openapi()),
                            headers={"Content-Security-Policy": "default-src 'none'; style-src 'unsafe-inline'"})
