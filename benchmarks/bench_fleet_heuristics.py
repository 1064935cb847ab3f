"""Sequential planners on fleets: chain order against time order.

greedy (rules earliest / probability / scenario), mdp (depth 3) and mcts,
each with ``fleet_order=chain`` (satellite 0's day first, the behaviour
before decisions in time order) and ``fleet_order=time`` (the default), on

* a synthetic 3-satellite, 300-target, 24-h fleet
  (``random_fleet_instance(300, 3, horizon=86400, seed=0)``, held-out
  evaluation set from the same call), and
* every ``/tmp/fleetbench/*.npz`` (an engine-made fleet day; its
  ``.eval.npz`` beside it gives the realised figures) that exists.

Prints and records the expected reward (planning scenarios), the realised
mean (held-out scenarios), the collects per satellite and the wall time.

    python benchmarks/bench_fleet_heuristics.py [--extra GLOB] [--time-limit S]
"""

from __future__ import annotations

import argparse
import glob
import time
from pathlib import Path
from typing import Any

import numpy as np
from record import header, write

from tasking_opt.engine.synthetic import random_fleet_instance
from tasking_opt.evaluate import expected_reward, is_feasible, score
from tasking_opt.instance import EvaluationSet, Instance
from tasking_opt.io import read_evaluation, read_instance
from tasking_opt.solvers import solve

OUT = Path(__file__).parent / "results" / "bench_fleet_heuristics.json"
RUNS: list[tuple[str, dict[str, Any]]] = [
    ("greedy", {"rule": "earliest"}),
    ("greedy", {"rule": "probability"}),
    ("greedy", {"rule": "scenario"}),
    ("mdp", {"depth": 3}),
    ("mcts", {"seed": 0}),
]


def _days(extra: str) -> list[tuple[str, Instance, EvaluationSet | None]]:
    """The synthetic fleet and the engine-made ones found by ``extra``."""
    inst, ev = random_fleet_instance(300, 3, horizon=86400.0, seed=0)
    days: list[tuple[str, Instance, EvaluationSet | None]] = [
        ("synthetic 3 sat, 300 targets, 24 h", inst, ev)]
    for path in sorted(glob.glob(extra)):
        if path.endswith(".eval.npz"):
            continue
        ev_path = Path(path.removesuffix(".npz") + ".eval.npz")
        days.append((path, read_instance(path),
                     read_evaluation(ev_path) if ev_path.exists() else None))
    return days


def _row(day: str, inst: Instance, ev: EvaluationSet | None, solver: str,
         opts: dict[str, Any], order: str, limit: float | None
         ) -> dict[str, Any]:
    """One run, scored."""
    t = time.perf_counter()
    res = solve(inst, solver, time_limit=limit, fleet_order=order, **opts)
    wall = time.perf_counter() - t
    s = score(res.plan, inst, ev)
    per_sat = np.bincount(inst.collect_satellite[res.plan.collects],
                          minlength=inst.num_satellites)
    return {
        "day": day, "solver": solver,
        "options": {k: v for k, v in opts.items() if k != "seed"},
        "fleet_order": order, "wall_s": round(wall, 2),
        "feasible": bool(is_feasible(res.plan, inst).ok),
        "expected": round(expected_reward(res.plan, inst), 3),
        "realised_mean": (None if ev is None
                          else round(float(s.realised_mean), 3)),
        "collects_per_satellite": per_sat.tolist(),
        "termination": str(res.termination),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--extra", default="/tmp/fleetbench/*.npz",
                    help="glob of engine-made fleet days")
    ap.add_argument("--time-limit", type=float, default=None,
                    help="per run, s (none by default)")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    rec = header("bench_fleet_heuristics")
    rows = []
    for day, inst, ev in _days(args.extra):
        print(f"{day}: {inst.num_satellites} satellites, "
              f"{inst.num_targets} targets, {inst.num_collects} collects")
        solve(inst, "mdp", depth=1)  # compiled kernels in memory first
        for solver, opts in RUNS:
            for order in ("chain", "time"):
                r = _row(day, inst, ev, solver, opts, order, args.time_limit)
                rows.append(r)
                print(f"  {solver:6} {opts.get('rule', ''):11} {order:5} "
                      f"expected {r['expected']:9.2f}  realised "
                      f"{r['realised_mean']}  per sat "
                      f"{r['collects_per_satellite']}  {r['wall_s']} s")
                rec["rows"] = rows
                write(args.out, rec)


if __name__ == "__main__":
    main()
