"""``tasking-opt evaluate INSTANCE EVALSET PLAN...``: reward statistics."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..evaluate import score
from ..io import read_evaluation, read_instance, read_plan
from ._table import table


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "evaluate",
        help="score plans on an evaluation set (held-out scenarios)",
        description="Check each plan with the shared scorer and print its "
        "nominal and expected reward and its realised reward over the "
        "evaluation scenarios (mean, sample sd, 5/50/95 % quantiles). A plan "
        "that cannot be flown on the instance gets no rewards: its row says "
        "'no', stderr says why, and the exit code is 1.",
    )
    p.add_argument("instance", help="instance .npz")
    p.add_argument("evaluation", help="evaluation set .npz")
    p.add_argument("plan", nargs="+", help="plan .json files")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    inst = read_instance(args.instance)
    ev = read_evaluation(args.evaluation)
    try:
        ev.check_matches(inst)
    except Exception as exc:
        raise type(exc)(exc.field, exc.problem, args.evaluation) from None
    rows = []
    infeasible = 0
    for path in args.plan:
        plan = read_plan(path)
        s = score(plan, inst, ev)
        if not s.feasible:
            infeasible += 1
            print(f"error: {path}: plan: infeasible on the instance, not "
                  f"scored: {s.reason}", file=sys.stderr)
            rows.append((Path(path).name, plan.solver or "-", "no",
                         s.num_collects) + (None,) * 6)
            continue
        rows.append((
            Path(path).name, plan.solver or "-", "yes", s.num_collects,
            s.nominal, s.expected, s.realised_mean, s.realised_sd,
            s.realised_q05, s.realised_q95,
        ))
    print(table(rows, ["plan", "solver", "feasible", "collects", "nominal",
                       "expected", "mean", "sd", "q05", "q95"]))
    print(f"({ev.num_scenarios} evaluation scenarios)")
    return 1 if infeasible else 0
