"""``tasking-opt solve INSTANCE --solver NAME -o PLAN``."""

from __future__ import annotations

import argparse
import tomllib
from pathlib import Path
from typing import Any

from ..evaluate import score
from ..exceptions import InvalidInstanceError, InvalidPlanError, SolverError
from ..instance import EvaluationSet, Instance
from ..io import read_evaluation, read_instance, read_plan, write
from ..plan import Plan
from ..solvers import solve
from ._options import add_progress_flags, check_outputs
from ._progress import clock_bar


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "solve",
        help="solve an instance and write the plan",
        description="Solve INSTANCE with a registered solver (see "
        "'tasking-opt solvers -l'), write the plan as JSON and print a "
        "summary. Options come from --config TOML (keys: solver, "
        "time_limit, seed, threads, gap, and an [options] table), then "
        "from the flags, which win. Every input is checked before the "
        "solve starts: the output may not be an input and must be "
        "writable, the evaluation set and the warm-start plan must belong "
        "to INSTANCE.",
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
    add_progress_flags(p)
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


def solver_kwargs(args: argparse.Namespace,
                  cfg: dict[str, Any]) -> dict[str, Any]:
    """The options for :func:`tasking_opt.solvers.solve`: the config's,
    then the flags'."""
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
    if args.verbose_solver:
        kw["verbose"] = True
    return kw


def read_evaluation_for(path: Path, inst: Instance) -> EvaluationSet:
    """The evaluation set at ``path``, refused unless it belongs to
    ``inst``."""
    ev = read_evaluation(path)
    try:
        ev.check_matches(inst)
    except InvalidInstanceError as exc:
        raise exc.with_file(path) from None
    return ev


def read_warm_start(path: Path, inst: Instance) -> Plan:
    """The plan at ``path``, refused unless it was made for ``inst``: the
    fingerprint it names (if any) is the instance's and every collect index
    is one of its collects."""
    plan = read_plan(path)
    fp = plan.instance_fingerprint
    if fp is not None and fp != inst.fingerprint:
        raise InvalidPlanError(
            "instance_fingerprint", f"plan was made for another instance "
            f"({fp[:12]}, not {inst.fingerprint[:12]})", path)
    idx = plan.collects
    bad = (idx < 0) | (idx >= inst.num_collects)
    if bad.any():
        raise InvalidPlanError(
            "collects", f"collect {int(idx[bad][0])} is not one of the "
            f"instance's {inst.num_collects} collects (plan made for "
            f"another instance?)", path)
    return plan


def _limit(kw: dict[str, Any]) -> float | None:
    """The time limit the solve will keep, s, if one was given."""
    try:
        return float(kw["time_limit"])
    except (KeyError, TypeError, ValueError):
        return None  # none given, or a bad value the solver refuses


def run(args: argparse.Namespace) -> int:
    check_outputs([args.output], create=False, inputs=[
        args.instance, args.evaluation, args.warm_start, args.config])
    cfg = load_config(args.config) if args.config else {}
    solver = args.solver or cfg.get("solver") or "milp"
    kw = solver_kwargs(args, cfg)
    inst = read_instance(args.instance)
    ev = (read_evaluation_for(args.evaluation, inst) if args.evaluation
          else None)
    if args.warm_start:
        kw["initial_plan"] = read_warm_start(args.warm_start, inst)
    with clock_bar(f"solve ({solver})", _limit(kw),
                   enabled=not args.quiet):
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
