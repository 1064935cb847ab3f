"""``tasking-opt run``: the main job on the embedded default scenario.

Generate an instance with the orbit engine (small: see
``tasking_opt/data/default.toml``), solve it with the greedy baseline and,
where available, the MILP, and score every plan on the held-out
evaluation scenarios.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ..engine.scenario import default_scenario_path
from ..evaluate import score
from ..exceptions import InvalidScenarioError, SolverError
from ..io import write, write_together
from ._options import check_outputs
from ._table import table
from .generate import (
    add_scenario_arguments,
    ensembles_from_args,
    scenario_from_args,
    summary_rows,
)

__all__ = ["add_parser", "run"]

#: Solvers tried in order; missing or unavailable ones are skipped.
SOLVERS = ("greedy", "milp")


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run",
        help="generate the embedded default instance, solve it, evaluate",
        description="The whole pipeline on the embedded default scenario "
        "(or --scenario): orbit engine -> instance -> greedy and MILP "
        "plans -> realised reward on the evaluation scenarios.",
    )
    p.add_argument("--scenario", type=Path, default=None,
                   help="scenario .toml (default: the embedded one)")
    add_scenario_arguments(p, scenario=False)
    p.add_argument("--time-limit", type=float, default=60.0,
                   help="per-solver time limit, s (default 60)")
    p.add_argument("-o", "--output", type=Path, metavar="DIR",
                   help="also write the instance, evaluation set and plans "
                   "into DIR")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..engine.generate import generate
    from ..solvers import get_solver, solve

    path = args.scenario or default_scenario_path()
    scenario = scenario_from_args(args, path)
    if args.output:
        check_outputs([], folders=[args.output],
                      inputs=[args.scenario, args.targets_file])
    timings: dict[str, float] = {}
    if scenario.is_fleet:
        raise InvalidScenarioError(
            f"{path}: satellites: run takes a one-satellite scenario; "
            "make a fleet instance with tasking-opt generate")
    linear, evaluation_linear = ensembles_from_args(args)
    inst, ev = generate(scenario, linear=linear,
                        evaluation_linear=evaluation_linear,
                        scheduler=args.scheduler, workers=args.workers,
                        progress=not args.quiet, timings=timings)
    print(table(summary_rows(inst, ev, timings)))
    print()
    if args.output:
        args.output.mkdir(parents=True, exist_ok=True)
        write_together([(inst, args.output / f"{inst.name}.npz"),
                        (ev, args.output / f"{inst.name}.eval.npz")])
    rows = []
    for name in SOLVERS:
        try:
            if not get_solver(name)().available():
                continue
        except SolverError:
            continue
        t0 = time.perf_counter()
        res = solve(inst, solver=name, time_limit=args.time_limit)
        wall = time.perf_counter() - t0
        s = score(res.plan, inst, ev)
        rows.append((name, res.termination.value, wall, s.num_collects,
                     s.nominal, s.expected, s.realised_mean, s.realised_sd,
                     s.realised_q05, s.realised_q95))
        if args.output:
            write(res.plan, args.output / f"{inst.name}.{name}.plan.json")
    print(table(rows, ["solver", "stop", "time s", "collects", "nominal",
                       "expected", "mean", "sd", "q05", "q95"]))
    print(f"(realised reward over {ev.num_scenarios} evaluation scenarios; "
          f"{inst.num_targets} targets, seed {inst.meta.seed})")
    if args.output:
        print(f"wrote {args.output}/")
    return 0
