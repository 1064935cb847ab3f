"""``tasking-opt validate FILE...``: check files; exit 0 iff all are valid."""

from __future__ import annotations

import argparse
import sys

from ..exceptions import TaskingError
from ..io import read


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "validate",
        help="check instance, evaluation and plan files against the format",
        description="Check each file against format v2 (or v1; shapes, dtypes, "
        "ranges, ordering, indices, version). Prints 'ok' or the problem "
        "per file; exit code 0 iff every file is valid.",
    )
    p.add_argument("file", nargs="+")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    bad = 0
    for path in args.file:
        try:
            read(path)
        except TaskingError as exc:
            bad += 1
            print(f"error: {exc}", file=sys.stderr)
        else:
            print(f"ok: {path}")
    return 1 if bad else 0
