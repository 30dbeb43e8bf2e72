"""The ``humanimation`` command line: a thin layer over the library.

Each sub-command lives in its own module in :mod:`humanimation.commands`
and provides ``register(subparsers)``, which adds its parser (with help
text and an example) and sets ``func(args) -> int``.  Library errors
(:class:`~humanimation.errors.InputError`) and command lines that do not
parse become ``Error: <message>`` and exit code 1.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys

from . import __version__, commands
from .errors import InputError


class UsageError(Exception):
    """A command line that does not parse (unknown option, missing argument, bad choice)."""


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error becomes ``Error: ...`` and exit code 1 like every other bad input
    (argparse itself exits with 2); ``--help`` and ``--version`` still exit 0."""

    def error(self, message):
        raise UsageError(f"{message}\n{self.format_usage().rstrip()}\n"
                         f"(run '{self.prog} --help' for the options and an example)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="humanimation",
        description="3D skeleton animation of one person from one ordinary camera.",
        epilog="Run 'humanimation COMMAND --help' for a command's options and an example.",
    )
    parser.add_argument("--version", action="version", version=f"humanimation {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as e:
        print(f"Error: {e}", file=sys.stderr)
        return 1
    if not getattr(args, "func", None):
        parser.print_help()
        return 1
    try:
        return int(args.func(args) or 0)
    except InputError as e:
        print(f"Error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("Error: interrupted", file=sys.stderr)
        return 130
    except OSError as e:
        print(f"Error: {e.strerror or e}{': ' + str(e.filename) if e.filename else ''}", file=sys.stderr)
        return 1
    except Exception as e:  # a bug, not bad input: say so without a traceback unless asked
        if os.environ.get("HUMANIMATION_DEBUG"):
            raise
        print(f"Error: internal error ({type(e).__name__}: {e}); rerun with HUMANIMATION_DEBUG=1 "
              "for the traceback and please report it", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
