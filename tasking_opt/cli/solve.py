"""``tasking-opt solve INSTANCE --solver NAME -o PLAN``."""

from __future__ import annotations

import argparse
import tomllib
from pathlib import Path
from typing import Any

from ..evaluate import score
from ..exceptions import SolverError
from ..io import read_evaluation, read_instance, read_plan, write
from ..solvers import solve


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "solve",
        help="solve an instance and write the plan",
        description="Solve INSTANCE with a registered solver (see "
        "'tasking-opt solvers -l'), write the plan as JSON and print a "
        "summary. Options come from --config TOML (keys: solver, "
        "time_limit, seed, threads, gap, and an [options] table), then "
        "from the flags, which win.",
    )
    p.add_argument("instance", help="instance .npz")
    p.add_argument("--solver", "-s", help="solver name (default: milp, or "
                   "the config's 'solver')")
    p.add_argument("--config", "-c", type=Path,
                   help="TOML file of solver settings, e.g. models/solvers/"
                   "milp-strong.toml")
    p.add_argument("--time-limit", type=float, help="wall-clock limit, s")
    p.add_argument("--seed", type=int, help="seed (default 0)")
    p.add_argument("--threads", type=int, help="backend threads")
    p.add_argument("--gap", type=float, help="relative gap to stop at")
    p.add_argument("--warm-start", type=Path, metavar="PLAN",
                   help="plan .json to start from")
    p.add_argument("--option", "-O", action="append", default=[],
                   metavar="KEY=VALUE", help="solver-specific option "
                   "(repeatable), e.g. -O formulation=strong")
    p.add_argument("--evaluation", "-e", type=Path,
                   help="also score the plan on this evaluation set")
    p.add_argument("--verbose-solver", action="store_true",
                   help="show the backend's log")
    p.add_argument("-o", "--output", type=Path, required=True,
                   help="plan .json to write")
    p.set_defaults(func=run)


def load_config(path: Path) -> dict[str, Any]:
    """Read a solver-settings TOML file."""
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise SolverError(f"{path}: config file does not exist") from None
    except tomllib.TOMLDecodeError as exc:
        raise SolverError(f"{path}: not valid TOML ({exc})") from None
    allowed = {"solver", "time_limit", "seed", "threads", "gap", "options",
               "description"}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise SolverError(f"{path}: unknown key {unknown[0]!r}")
    opts = data.get("options", {})
    if not isinstance(opts, dict):
        raise SolverError(f"{path}: 'options' must be a table")
    return data


def run(args: argparse.Namespace) -> int:
    cfg = load_config(args.config) if args.config else {}
    solver = args.solver or cfg.get("solver") or "milp"
    kw: dict[str, Any] = dict(cfg.get("options", {}))
    for key in ("time_limit", "seed", "threads", "gap"):
        if key in cfg:
            kw[key] = cfg[key]
        if getattr(args, key) is not None:
            kw[key] = getattr(args, key)
    for item in args.option:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise SolverError(f"--option {item!r} must look like KEY=VALUE")
        kw[key.strip().replace("-", "_")] = value.strip()
    if args.warm_start:
        kw["initial_plan"] = read_plan(args.warm_start)
    if args.verbose_solver:
        kw["verbose"] = True
    inst = read_instance(args.instance)
    ev = read_evaluation(args.evaluation) if args.evaluation else None
    res = solve(inst, solver=solver, **kw)
    write(res.plan, args.output)
    print(res.summary())
    if ev is not None:
        s = score(res.plan, inst, ev)
        print(f"realised reward on {s.num_evaluation} evaluation scenarios: "
              f"mean {s.realised_mean:.2f}, sd {s.realised_sd:.2f}, "
              f"5-95 % [{s.realised_q05:.1f}, {s.realised_q95:.1f}]")
    print(f"plan written to {args.output}")
    return 0
