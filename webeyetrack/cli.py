"""The ``webeyetrack`` command line.

Each sub-command lives in its own module that exposes ``register(subparsers)``; the module adds
its parser(s) and sets ``func`` to a callable taking the parsed ``argparse.Namespace`` and
returning an exit code. Modules keep heavy imports (TensorFlow, MediaPipe) inside their functions
so that ``webeyetrack --help`` stays fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys

#: Modules that register sub-commands, in the order they appear in ``--help``.
COMMAND_MODULES = [
    "webeyetrack.commands.serve",
    "webeyetrack.commands.build_assets",
    "webeyetrack.preprocess",
    "webeyetrack.server.cli",
    "webeyetrack.training.blazegaze.cli",
    "webeyetrack.training.synth.cli",
    "webeyetrack.commands.track",
]


class CLIError(Exception):
    """An error the user can fix; printed without a traceback."""


class _DeprecatedAlias(argparse.Action):
    """An old spelling of an option: accepted (with a warning), absent from ``--help``."""

    def __init__(self, option_strings, dest, new: str = "", **kwargs):
        self.new = new
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        print(f"warning: {option_string} is deprecated, use {self.new}", file=sys.stderr)
        setattr(namespace, self.dest, values)


def add_deprecated_alias(container, old: str, new: str, dest: str, **kwargs) -> None:
    """Accept ``old`` as a hidden alias of option ``new`` (same ``dest``, same ``type``)."""
    container.add_argument(old, dest=dest, action=_DeprecatedAlias, new=new, help=argparse.SUPPRESS,
                           default=argparse.SUPPRESS, **kwargs)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="webeyetrack",
        description="Webcam eye tracking: geometry, synthetic data, training, tracking and the study server.",
    )
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def _version() -> str:
    from webeyetrack import __version__

    return f"webeyetrack {__version__}"


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except CLIError as exc:
        print(f"webeyetrack {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
