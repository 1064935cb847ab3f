"""``tasking-opt solvers``: list the registered solvers and their options."""

from __future__ import annotations

import argparse

from ..solvers import get_solver, solver_names
from ._table import table


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "solvers",
        help="list the solvers, a line each (with -l: their options)",
        description="List every registered solver with a one-line "
        "description; --long adds each solver's own options.",
    )
    p.add_argument("-l", "--long", action="store_true",
                   help="also list each solver's options")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    rows = []
    for name in solver_names():
        cls = get_solver(name)
        ok = cls().available()
        rows.append((name, "yes" if ok else "no", cls.description))
    print(table(rows, ["solver", "available", "description"]))
    if args.long:
        for name in solver_names():
            cls = get_solver(name)
            print(f"\n{name} options:")
            opts = [
                (k, o.type.__name__, o.default, o.help)
                for k, o in cls.options.items()
            ]
            print(table(opts, ["option", "type", "default", "help"])
                  if opts else "  (none)")
        print("\ncommon options: time_limit, seed, threads, gap, verbose, "
              "initial_plan")
    return 0
