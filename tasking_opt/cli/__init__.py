"""The ``tasking-opt`` command line.

Each subcommand lives in its own module exposing ``add_parser(subparsers)``,
which registers the parser and sets ``func`` to a ``run(args) -> int``.
Every error, of this package, of the operating system or of the command
line itself, prints one ``error: ...`` line and exits 1, with no
traceback; a reader that closes the pipe early (``| head``) ends the
command quietly.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
from collections.abc import Sequence
from typing import NoReturn

from .._version import __version__
from ..exceptions import TaskingError

__all__ = ["main"]

# In the order `tasking-opt --help` lists them.
_COMMANDS = (
    "run",
    "generate",
    "uncertainty",
    "info",
    "validate",
    "solvers",
    "solve",
    "evaluate",
    "export",
    "compare",
    "reproduce",
    "scenarios",
    "calibration",
)


class UsageError(Exception):
    """A command line that argparse refuses."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one ``error:`` line and exit 1,
    like every other error (argparse prints the usage and exits 2)."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: {message} (see '{self.prog} --help')")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="tasking-opt",
        description=(
            "Satellite image tasking under orbit prediction uncertainty: "
            "generate instances, solve them, evaluate plans."
        ),
    )
    parser.add_argument(
        "--version", action="version", version=f"%(prog)s {__version__}"
    )
    parser.add_argument(
        "-v", "--verbose", action="store_true", help="log progress details"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _COMMANDS:
        try:
            mod = importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"{__name__}.{name}":
                continue  # command not built yet
            raise
        mod.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except SystemExit as exc:  # --help, --version
        return exc.code if isinstance(exc.code, int) else 0
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.WARNING,
        format="%(message)s",
    )
    if not getattr(args, "func", None):
        parser.print_help()
        return 1
    return _run(args)


def _run(args: argparse.Namespace) -> int:
    try:
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # a closed pipe shows here, not at exit
        return code
    except TaskingError as exc:
        print(f"error: {exc}", file=sys.stderr)
    except BrokenPipeError:
        _drop_stdout()
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"error: {where}{exc.strerror or exc}", file=sys.stderr)
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    return 1


def _drop_stdout() -> None:
    """Point stdout at /dev/null, so that the interpreter's last flush
    does not raise again once the reader has gone."""
    try:
        fd = os.open(os.devnull, os.O_WRONLY)
        os.dup2(fd, sys.stdout.fileno())
    except (OSError, ValueError):  # stdout is no real file (tests)
        pass


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
