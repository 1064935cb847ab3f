"""The CP-SAT targets: ``cpsat`` and ``milp`` (engine auto) against
today's HiGHS-only ``milp`` (``engine=highs``) on the same days and limits.

Cases (each solver gets the case's limit, ``--threads`` threads, seed 0):

* ``dense60``: the three dense days ``random_instance(60, horizon=1800,
  seed=0..2, reward="random")``, 30 s each; the target is a proof;
* ``r400``: ``random_instance(400, seed=0, reward="random")``, 120 s; the
  target is a plan of at least 2070;
* any instance file given with ``--instance`` (the engine-made 600- and
  1200-target paper days), ``--instance-limit`` s (60, the study's limit);
  the target is no worse than ``engine=highs``.
* ``--windows``: the LNS windows of the 5,000-target days with CP-SAT
  (``engine=cpsat``) against HiGHS, ``method`` as ``auto`` picks it, on
  ``random_instance(5000, horizon=86400, seed=0)`` and any
  ``--window-instance`` files, ``--window-limit`` s (600).

Usage::

    python benchmarks/bench_cpsat.py --cases dense60 r400 \\
        --instance out/paper-600t-1000m.npz out/paper-1200t-1000m.npz \\
        -o benchmarks/results/bench_cpsat.json
    python benchmarks/bench_cpsat.py --cases --windows \\
        -o benchmarks/results/bench_cpsat_windows.json

Timings are wall-clock on whatever machine runs it; run it idle.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from record import header, write

from tasking_opt.engine.synthetic import chain_instance, random_instance
from tasking_opt.io import read_instance
from tasking_opt.solvers import solve
from tasking_opt.solvers.milp.solver import engines_used

#: label -> (solver, options)
CONFIGS: dict[str, tuple[str, dict[str, Any]]] = {
    "milp engine=highs": ("milp", {"engine": "highs"}),
    "milp (auto)": ("milp", {}),
    "cpsat": ("cpsat", {}),
}
#: windows: CP-SAT on clique windows (its flow models solve poorly)
WINDOW_CONFIGS: dict[str, tuple[str, dict[str, Any]]] = {
    "milp engine=highs": ("milp", {"engine": "highs"}),
    "milp engine=cpsat": ("milp", {"engine": "cpsat",
                                   "lns_formulation": "clique"}),
}


def cases(names: list[str], paths: list[str], limit: float,
          ) -> list[tuple[str, Any, float]]:
    """(label, instance, time limit) of every day to run."""
    out = []
    if "dense60" in names:
        out += [(f"random_instance(60, horizon=1800, seed={s}, "
                 "reward='random')",
                 random_instance(60, horizon=1800.0, seed=s,
                                 reward="random")[0], 30.0)
                for s in (0, 1, 2)]
    if "r400" in names:
        out.append(("random_instance(400, seed=0, reward='random')",
                    random_instance(400, seed=0, reward="random")[0], 120.0))
    out += [(Path(p).name, read_instance(p), limit) for p in paths]
    return out


def run(inst: Any, solver: str, opts: dict[str, Any], limit: float,
        threads: int | None) -> dict[str, Any]:
    """One timed solve: the row of the table."""
    t0 = time.perf_counter()
    res = solve(inst, solver=solver, time_limit=limit, threads=threads,
                seed=0, **opts)
    wall = time.perf_counter() - t0
    gap = (None if res.bound is None else
           round(100 * (res.bound - res.objective) / max(abs(res.bound),
                                                         1e-9), 3))
    engines = sorted(engines_used(res.details))
    return {"termination": res.termination.value,
            "objective": round(res.objective, 4),
            "bound": None if res.bound is None else round(res.bound, 4),
            "gap_percent": gap, "wall_s": round(wall, 2),
            "engines": engines, "method": res.details.get("method"),
            "version": res.solver_version}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", nargs="*", default=["dense60", "r400"],
                    choices=["dense60", "r400"])
    ap.add_argument("--instance", nargs="*", default=[])
    ap.add_argument("--instance-limit", type=float, default=60.0)
    ap.add_argument("--windows", action="store_true")
    ap.add_argument("--window-instance", nargs="*", default=[])
    ap.add_argument("--window-limit", type=float, default=600.0)
    ap.add_argument("--threads", type=int, default=None,
                    help="threads of each run (default: each engine's own; "
                    "CP-SAT: 8 search workers)")
    ap.add_argument("-o", "--output", type=Path)
    args = ap.parse_args(argv)
    record = header("bench_cpsat.py: cpsat and milp (engine auto) against "
                    "milp with engine=highs, same limits, seed 0")
    todo = [(label, inst, limit, CONFIGS) for label, inst, limit in
            cases(args.cases, args.instance, args.instance_limit)]
    if args.windows:
        big = [("random_instance(5000, horizon=86400, seed=0)",
                random_instance(5000, horizon=86400.0, seed=0)[0])]
        big += [(Path(p).name, read_instance(p))
                for p in args.window_instance]
        todo += [(label, inst, args.window_limit, WINDOW_CONFIGS)
                 for label, inst in big]
    # imports loaded and the compiled DPs built before the clocks: a
    # dense 12-target day runs column generation and its fixing too
    warm = random_instance(12, horizon=600.0, seed=4, reward="random")[0]
    for solver in ("milp", "cpsat"):
        solve(chain_instance(3), solver=solver, threads=1)
        solve(warm, solver=solver, threads=1, time_limit=10.0)
    rows = []
    for label, inst, limit, configs in todo:
        print(f"\n{label}: {inst.num_collects:,} collects, {limit:g} s",
              flush=True)
        for name, (solver, opts) in configs.items():
            row = {"case": label, "collects": inst.num_collects,
                   "config": name, "limit_s": limit,
                   **run(inst, solver, opts, limit, args.threads)}
            rows.append(row)
            print(f"  {name:<18} {row['termination']:<10} "
                  f"{row['objective']:>10.2f} / {row['bound']!s:>10} "
                  f"gap {row['gap_percent']!s:>6} %  "
                  f"{row['wall_s']:>7.1f} s  {','.join(row['engines'])}",
                  flush=True)
    if args.output is not None:
        record.update({"threads": args.threads, "rows": rows})
        write(args.output, record)
    return 0


if __name__ == "__main__":
    sys.exit(main())
