"""``webeyetrack admin ...``: researcher accounts and database migrations.

    webeyetrack admin create-researcher NAME     # prints the token ONCE; only its hash is stored
    webeyetrack admin list-researchers
    webeyetrack admin revoke-researcher NAME
    webeyetrack admin migrate                    # apply Alembic migrations (also done at startup)
    webeyetrack admin purge-recordings [--dry-run]   # delete recordings past their study's retention

The database is the server's: ``--data-dir`` / ``--database-url`` or the same environment
variables as ``webeyetrack serve`` (``WEBEYETRACK_DATA_DIR``, ``DATABASE_URL``).
"""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("admin", help="study server administration (researcher tokens, migrations)")
    p.add_argument("--data-dir", default=None, help="server data directory (SQLite database)")
    p.add_argument("--database-url", default=None, help="SQLAlchemy/PostgreSQL URL instead of SQLite")
    asub = p.add_subparsers(dest="admin_command", metavar="ACTION", required=True)
    c = asub.add_parser("create-researcher", help="create a researcher and print its API token once")
    c.add_argument("name")
    c.set_defaults(func=_create)
    lst = asub.add_parser("list-researchers", help="list researchers (never their tokens)")
    lst.set_defaults(func=_list)
    r = asub.add_parser("revoke-researcher", help="disable a researcher's token")
    r.add_argument("name")
    r.set_defaults(func=_revoke)
    m = asub.add_parser("migrate", help="apply database migrations")
    m.set_defaults(func=_migrate)
    pr = asub.add_parser("purge-recordings",
                         help="delete webcam recordings older than their study's retention_days (audited); "
                              "`webeyetrack serve` also does this at start-up and hourly")
    pr.add_argument("--dry-run", action="store_true", help="only say what would be deleted")
    pr.set_defaults(func=_purge_recordings)


def database_errors() -> tuple[type[BaseException], ...]:
    """What opening or migrating the database raises when its place is unusable."""
    from sqlalchemy.exc import SQLAlchemyError

    return (OSError, SQLAlchemyError)


def describe_database_error(settings, exc: BaseException) -> str:
    where = (f"the data directory {settings.data_dir}" if settings.sqlalchemy_url.startswith("sqlite")
             else "DATABASE_URL")
    first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
    return f"cannot open the database in {where}: {first}"


def load_settings(**overrides):
    """The server settings from the environment (plus ``overrides``); bad values are a CLIError."""
    from pydantic import ValidationError
    from webeyetrack.server.settings import Settings

    from webeyetrack.cli import CLIError

    try:
        return Settings(**overrides)
    except ValidationError as exc:
        raise CLIError(f"bad server setting: {exc.errors()[0].get('loc')}: {exc.errors()[0].get('msg')}") from None


def open_database(settings):
    """The settings' database with its migrations applied; an unusable one is a CLIError."""
    from webeyetrack.server import migrate
    from webeyetrack.server.db import database_from_settings

    from webeyetrack.cli import CLIError

    try:
        db = database_from_settings(settings)
        migrate.upgrade(db.engine)
    except database_errors() as exc:
        raise CLIError(describe_database_error(settings, exc)) from None
    return db


def _settings(args: argparse.Namespace):
    overrides = {}
    if args.data_dir:
        overrides["data_dir"] = args.data_dir
    if args.database_url:
        overrides["database_url"] = args.database_url
    return load_settings(**overrides)


def _database(args: argparse.Namespace):
    return open_database(_settings(args))


def create_researcher(db, name: str) -> str:
    """Create researcher ``name``; return its token (the only time it exists in clear)."""
    from sqlalchemy import select
    from webeyetrack.server import models
    from webeyetrack.server.security import RESEARCHER_PREFIX, hash_token, new_token

    from webeyetrack.cli import CLIError

    name = name.strip()
    if not name or len(name) > 100:
        raise CLIError("researcher name must be 1-100 characters")
    token = new_token(RESEARCHER_PREFIX)
    with db.write() as s:
        if s.execute(select(models.Researcher.id).where(models.Researcher.name == name)).first():
            raise CLIError(f"researcher {name!r} exists already (revoke it or pick another name)")
        s.add(models.Researcher(name=name, token_hash=hash_token(token)))
    return token


def _create(args: argparse.Namespace) -> int:
    db = _database(args)
    token = create_researcher(db, args.name)
    print(f"researcher {args.name.strip()!r} created. API token (shown once, store it safely):")
    print(token)
    return 0


def _list(args: argparse.Namespace) -> int:
    from sqlalchemy import select
    from webeyetrack.server import models

    db = _database(args)
    with db.read() as s:
        rows = s.execute(select(models.Researcher).order_by(models.Researcher.id)).scalars().all()
        for r in rows:
            print(f"{r.id}\t{r.name}\t{'active' if r.active else 'revoked'}\t{r.created_at:%Y-%m-%d %H:%M}")
    return 0


def _revoke(args: argparse.Namespace) -> int:
    from sqlalchemy import update
    from webeyetrack.server import models

    from webeyetrack.cli import CLIError

    db = _database(args)
    with db.write() as s:
        n = s.execute(update(models.Researcher).where(models.Researcher.name == args.name)
                      .values(active=False)).rowcount
    if not n:
        raise CLIError(f"no researcher named {args.name!r}")
    print(f"researcher {args.name!r} revoked")
    return 0


def _migrate(args: argparse.Namespace) -> int:
    from webeyetrack.server.migrate import current_revision

    db = _database(args)
    print(f"database at revision {current_revision(db.engine)}")
    return 0


def _purge_recordings(args: argparse.Namespace) -> int:
    from webeyetrack.server.recordings import purge_expired

    settings = _settings(args)
    db = open_database(settings)
    try:
        r = purge_expired(db, settings.data_dir, dry_run=args.dry_run)
    finally:
        db.dispose()
    verb = "would delete" if args.dry_run else "deleted"
    size = "" if args.dry_run else f" ({r['bytes']} bytes)"
    print(f"{verb} {r['recordings']} recording(s) of {r['sessions']} session(s) past their study's retention"
          f"{size}, and {r['orphan_dirs']} orphaned recording folder(s)")
    return 0
