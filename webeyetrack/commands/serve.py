"""``webeyetrack serve``: run the web app, its assets and the study API.

One process by default (SQLite or PostgreSQL); ``--workers N`` starts N uvicorn worker processes,
which needs PostgreSQL (``DATABASE_URL``): every worker shares the database, including the rate
limits (``rate_limits`` table). The server itself never believes ``X-Forwarded-For``: uvicorn's
proxy-header rewriting is off and the app trusts only ``WEBEYETRACK_TRUSTED_PROXIES``.
"""

from __future__ import annotations

import argparse


def _port(text: str) -> int:
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"port must be an integer, not {text!r}") from None
    if not 1 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"port must be 1-65535, not {port}")
    return port


def _workers(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"workers must be an integer, not {text!r}") from None
    if not 1 <= n <= 64:
        raise argparse.ArgumentTypeError(f"workers must be 1-64, not {n}")
    return n


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("serve", help="serve the web app, models and study API (default 127.0.0.1:8000)")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=_port, default=8000, help="TCP port, 1-65535 (default 8000)")
    p.add_argument("--data-dir", default=None, help="where the SQLite database and uploads live")
    p.add_argument("--workers", type=_workers, default=1,
                   help="server processes (default 1); more than 1 needs PostgreSQL (DATABASE_URL)")
    p.add_argument("--cross-origin-isolation", nargs="?", const="on", default=None, choices=("auto", "on", "off"),
                   help="COOP/COEP, so that pages are cross-origin isolated and the tracker runs wasm threads "
                        "(meshThreads): 'auto' (the default) isolates every page but the participant page of "
                        "a study with stimuli from elsewhere; the bare flag means 'on' (every page); 'off' "
                        "none. Same as WEBEYETRACK_CROSS_ORIGIN_ISOLATION")
    p.add_argument("--no-cross-origin-isolation", dest="cross_origin_isolation", action="store_const", const="off",
                   help="same as --cross-origin-isolation off")
    p.add_argument("--log-level", default="info")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import os

    import uvicorn

    from webeyetrack.cli import CLIError

    if args.data_dir:
        os.environ["WEBEYETRACK_DATA_DIR"] = args.data_dir
    if args.cross_origin_isolation:
        os.environ["WEBEYETRACK_CROSS_ORIGIN_ISOLATION"] = args.cross_origin_isolation
    from webeyetrack.server.app import create_app
    from webeyetrack.server.cli import database_errors, load_settings, open_database

    settings = load_settings()
    common = {"host": args.host, "port": args.port, "log_level": args.log_level, "proxy_headers": False}
    if args.workers == 1:
        try:
            app = create_app(settings)
        except database_errors() as exc:
            raise CLIError(_where(settings, exc)) from None
        uvicorn.run(app, **common)
        return 0
    if settings.sqlalchemy_url.startswith("sqlite"):
        raise CLIError("--workers > 1 needs PostgreSQL (set DATABASE_URL): SQLite is served by one process")
    open_database(settings).dispose()  # migrate once, before the workers start
    uvicorn.run("webeyetrack.server.app:create_app", factory=True, workers=args.workers, **common)
    return 0


def _where(settings, exc: Exception) -> str:
    from webeyetrack.server.cli import describe_database_error

    return describe_database_error(settings, exc)
