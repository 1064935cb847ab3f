"""HiGHS against CP-SAT on the same component models: which engine wins
where, by the model's size and conflict density.

Every day is split into its conflict components; the largest components
(at least ``--min-collects`` collects) are built as clique models and
solved cold by each engine with the same limit, threads and gap 0. One
row per component and engine: the traits (collects, conflict pairs per
collect, nonzeros), how the run ended, its plan, bound and seconds. The
``engine="auto"`` rule of ``tasking_opt.solvers.milp.backends.select``
(CPSAT_MAX_COLLECTS, CPSAT_MIN_DENSITY) is read off these rows.

Usage::

    python benchmarks/bench_engines.py                     # synthetic days
    python benchmarks/bench_engines.py --instance day.npz --limit 30 \\
        -o benchmarks/results/bench_engines.json

Timings are wall-clock on whatever machine runs it; run it idle.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from record import header, write

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.io import read_instance
from tasking_opt.solvers.milp.backends.cpsat import solve_cpsat
from tasking_opt.solvers.milp.backends.highs import solve_highs
from tasking_opt.solvers.milp.backends.select import pick_engine
from tasking_opt.solvers.milp.formulations.build import build
from tasking_opt.solvers.milp.methods.components import target_components

#: label -> random_instance keywords
SYNTHETIC: dict[str, dict[str, Any]] = {
    "dense60-s0": {"num_targets": 60, "horizon": 1800.0, "seed": 0,
                   "reward": "random"},
    "dense60-s1": {"num_targets": 60, "horizon": 1800.0, "seed": 1,
                   "reward": "random"},
    "dense60-s2": {"num_targets": 60, "horizon": 1800.0, "seed": 2,
                   "reward": "random"},
    # the density of the engine's 5,000-target day (5,000 / 24 h)
    "d100-0.48h": {"num_targets": 100, "horizon": 1728.0, "seed": 0},
    "d156-0.75h": {"num_targets": 156, "horizon": 2700.0, "seed": 0},
    # half and a quarter of the dense days' density
    "r60-1h-s0": {"num_targets": 60, "horizon": 3600.0, "seed": 0,
                  "reward": "random"},
    "r60-1h-s1": {"num_targets": 60, "horizon": 3600.0, "seed": 1,
                  "reward": "random"},
    "r60-2h-s0": {"num_targets": 60, "horizon": 7200.0, "seed": 0,
                  "reward": "random"},
    "r120-1h-s0": {"num_targets": 120, "horizon": 3600.0, "seed": 0,
                   "reward": "random"},
    "r200-2h": {"num_targets": 200, "horizon": 7200.0, "seed": 2,
                "reward": "random"},
    "r400-6h": {"num_targets": 400, "seed": 0, "reward": "random"},
    "r400-24h": {"num_targets": 400, "horizon": 86400.0, "seed": 0},
    "r1200-24h": {"num_targets": 1200, "horizon": 86400.0, "seed": 0},
}


def days(synthetic: list[str], paths: list[str]) -> list[tuple[str, Any]]:
    """(label, instance) of every day to run on."""
    out = [(k, random_instance(**SYNTHETIC[k])[0]) for k in synthetic]
    out += [(Path(p).stem, read_instance(p)) for p in paths]
    return out


def components(inst: Any, min_collects: int, largest: int,
               ) -> list[tuple[np.ndarray, int, int]]:
    """(collects, targets, conflict pairs) of the largest components."""
    split = target_components(inst)
    lab = split.label[inst.collects.target]
    size = np.bincount(lab, minlength=split.count)
    out = []
    for k in np.argsort(-size, kind="stable")[:largest]:
        idx = np.flatnonzero(lab == k)
        targets = np.unique(inst.collects.target[idx]).shape[0]
        if idx.size >= min_collects and targets > 1:
            out.append((idx, int(targets), int(split.pairs[k])))
    return out


def run(engine: str, model: Any, limit: float, threads: int | None,
        ) -> dict[str, Any]:
    """One cold run of ``engine`` on ``model``."""
    t0 = time.perf_counter()
    solve = solve_highs if engine == "highs" else solve_cpsat
    out = solve(model, time_limit=limit, threads=threads, gap=0.0)
    return {"engine": engine, "termination": out.termination.value,
            "objective": None if out.objective is None
            else round(out.objective, 4),
            "bound": None if out.bound is None else round(out.bound, 4),
            "seconds": round(time.perf_counter() - t0, 2)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--synthetic", nargs="*", default=list(SYNTHETIC),
                    choices=list(SYNTHETIC))
    ap.add_argument("--instance", nargs="*", default=[])
    ap.add_argument("--limit", type=float, default=30.0,
                    help="time limit of each run, s")
    ap.add_argument("--threads", type=int, default=None,
                    help="threads of each run (default: each engine's own; "
                    "CP-SAT: 8 search workers)")
    ap.add_argument("--min-collects", type=int, default=200)
    ap.add_argument("--largest", type=int, default=4,
                    help="components per day, largest first")
    ap.add_argument("-o", "--output", type=Path)
    args = ap.parse_args(argv)
    record = header("bench_engines.py: HiGHS and CP-SAT, cold, gap 0, on "
                    "the clique models of the largest conflict components")
    rows = []
    print(f"{'day':<22} {'collects':>8} {'pairs/c':>8} {'engine':<6} "
          f"{'end':<10} {'plan':>10} {'bound':>10} {'s':>7} {'auto':<6}")
    for label, inst in days(args.synthetic, args.instance):
        for idx, targets, pairs in components(inst, args.min_collects,
                                              args.largest):
            b = build(inst, "clique", "expected", idx)
            traits = {"day": label, "collects": int(idx.size),
                      "targets": targets, "pairs": pairs,
                      "pairs_per_collect": round(pairs / idx.size, 2),
                      "nonzeros": int(b.model.matrix().nnz),
                      "auto": pick_engine("auto", int(idx.size), pairs)}
            for engine in ("highs", "cpsat"):
                row = {**traits, **run(engine, b.model, args.limit,
                                       args.threads)}
                rows.append(row)
                print(f"{label:<22} {row['collects']:>8} "
                      f"{row['pairs_per_collect']:>8.1f} {engine:<6} "
                      f"{row['termination']:<10} {row['objective']!s:>10} "
                      f"{row['bound']!s:>10} {row['seconds']:>7.1f} "
                      f"{row['auto']:<6}", flush=True)
    if args.output is not None:
        record.update({"limit_s": args.limit, "threads": args.threads,
                       "rows": rows})
        write(args.output, record)
    return 0


if __name__ == "__main__":
    sys.exit(main())
