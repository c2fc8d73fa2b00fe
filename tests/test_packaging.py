"""Every Python package directory is listed in pyproject.toml (else a non-editable install,
as in the Dockerfile, would silently lack it) and the CLI registers its commands."""

import tomllib
from pathlib import Path

from webeyetrack.cli import build_parser

ROOT = Path(__file__).resolve().parent.parent
ROOTS = {"webeyetrack": ROOT / "webeyetrack", "webeyetrack.training": ROOT / "training", "webeyetrack.server": ROOT / "server"}


def test_all_package_dirs_are_listed():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = set()
    for name, base in ROOTS.items():
        for init in base.rglob("__init__.py"):
            rel = init.parent.relative_to(base)
            if any(part.startswith((".", "__")) for part in rel.parts):
                continue
            found.add(".".join([name, *rel.parts]))
    # webeyetrack.training and .server are nested under webeyetrack's own dir name space
    missing = found - listed
    assert not missing, f"add to [tool.setuptools] packages: {sorted(missing)}"


def test_cli_has_core_commands():
    names = set(build_parser()._subparsers._group_actions[0].choices)
    assert {"serve", "build-assets", "preprocess"} <= names
