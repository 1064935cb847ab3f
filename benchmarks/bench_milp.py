"""Speed and gap of the MILP planners on synthetic and engine-made days.

Runs each configuration on ``random_instance(N, horizon=86400)`` (1200
targets is shaped like the paper's 1200-target case: ~27k collects) and on
any instance files given with ``--instance``, and prints one row per run
beside the paper's MILP runtimes (Tables 3-4: 600 targets 130 s; 1200
targets not finished after 12 h; their machine, Gurobi via JuMP).

Usage::

    python benchmarks/bench_milp.py                         # 1200 targets
    python benchmarks/bench_milp.py --targets 5000 --configs lns \\
        --time-limit 600
    python benchmarks/bench_milp.py --instance instances/default/*.npz
    python benchmarks/bench_milp.py --targets --configs fixing pairwise \\
        --instance /work/runs/paper/instances/paper-600t-sigma-1000m.npz

Timings are wall-clock, model building included, on whatever machine runs
it; run it on an idle machine (``uptime`` is printed).
"""

from __future__ import annotations

import argparse
import logging
import os
import time
from typing import Any

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.io import read_instance
from tasking_opt.solvers import solve

# name -> milp options
CONFIGS: dict[str, dict[str, Any]] = {
    # what `tasking-opt solve --solver milp` does by default
    "auto": {},
    # one MILP over the whole day, not one per conflict component
    "auto-one": {"components": False},
    "pairwise": {"formulation": "pairwise", "method": "direct"},
    # strong = clique (window-pair clique rows); flow: unit-flow network
    "strong": {"formulation": "strong", "method": "direct"},
    "clique": {"formulation": "clique", "method": "direct"},
    "flow": {"formulation": "flow", "method": "direct"},
    # decompositions: the formulation is that of the subproblems
    "rolling": {"formulation": "pairwise", "method": "rolling"},
    "lns": {"formulation": "pairwise", "method": "lns"},
    "lns-flow": {"formulation": "flow", "method": "lns"},
    # Lagrangian fixing, then the MILP over the survivors (formulation =
    # that of the reduced MILPs); -lp: multipliers from the strong LP duals
    "fixing": {"formulation": "pairwise", "method": "lagrangian-fixing"},
    "fixing-clique": {"formulation": "clique",
                      "method": "lagrangian-fixing"},
    "lns-clique": {"formulation": "clique", "method": "lns"},
    "fixing-flow": {"formulation": "flow", "method": "lagrangian-fixing"},
    "fixing-lp": {"formulation": "pairwise", "method": "lagrangian-fixing",
                  "fix_multipliers": "lp"},
    "fixing-lp-flow": {"formulation": "flow",
                         "method": "lagrangian-fixing",
                         "fix_multipliers": "lp"},
}
PAPER = {600: "130 s", 1200: "> 12 h (unfinished)"}


def run(inst: Any, config: str, args: argparse.Namespace) -> dict:
    """One solve; returns a table row."""
    extra: dict[str, Any] = {}
    if args.fix_iterations and "lagrangian-fixing" in str(CONFIGS[config]):
        extra["fix_iterations"] = args.fix_iterations
    t0 = time.perf_counter()
    res = solve(
        inst, solver="milp", objective=args.objective,
        time_limit=args.time_limit, threads=args.threads, seed=args.seed,
        gap=args.gap, **CONFIGS[config], **extra,
    )
    wall = time.perf_counter() - t0
    d = res.details
    return {
        "instance": inst.name, "collects": inst.num_collects,
        "config": config, "method": d.get("method", ""),
        "termination": res.termination.value,
        "objective": res.objective,
        "bound": res.bound if res.bound is not None else float("nan"),
        "gap_pct": 100 * res.gap if res.gap is not None else float("nan"),
        "build_s": d.get("build_s", float("nan")),
        # lagrangian-fixing: collects in the last reduced MILP / level
        "kept": _kept(d),
        # direct: independent conflict components (1: one MILP)
        "components": d.get("components", 1),
        "wall_s": wall,
        "paper": PAPER.get(inst.num_targets, "-"),
    }


def _kept(d: dict) -> str:
    """Collects left after fixing (last level or reduced MILP), if any."""
    if d.get("reduced"):
        return str(d["reduced"]["collects"])
    if d.get("levels"):
        return f"{d['levels'][-1]['collects']} (level)"
    return str(d.get("kept", "-"))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--targets", type=int, nargs="*", default=[1200])
    p.add_argument("--instance", nargs="*", default=[])
    p.add_argument("--configs", nargs="+", default=["strong", "pairwise"],
                   choices=sorted(CONFIGS))
    p.add_argument("--objective", default="expected")
    p.add_argument("--time-limit", type=float, default=60.0)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--gap", type=float, default=1e-4)
    p.add_argument("--seed", type=int, default=0)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    p.add_argument("--fix-iterations", type=int, default=None,
                   help="lagrangian-fixing: subgradient steps")
    args = p.parse_args()
    print(f"# load: {os.getloadavg()} on {os.cpu_count()} cores; "
          f"objective={args.objective} time_limit={args.time_limit} s "
          f"threads={args.threads}", flush=True)
    insts = []
    for n in args.targets:
        t = time.perf_counter()
        inst, _ = random_instance(n, horizon=86400.0, seed=args.seed)
        print(f"# {inst.name}: {inst.num_collects} collects, "
              f"{inst.transitions.num_entries} compact entries, made in "
              f"{time.perf_counter() - t:.1f} s", flush=True)
        insts.append(inst)
    insts += [read_instance(f) for f in args.instance]
    cols = ["instance", "collects", "config", "method", "termination",
            "objective", "bound", "gap_pct", "build_s", "kept", "components",
            "wall_s", "paper"]
    print(" | ".join(cols), flush=True)
    for inst in insts:
        for c in args.configs:
            row = run(inst, c, args)
            print(" | ".join(
                f"{row[k]:.2f}" if isinstance(row[k], float) else str(row[k])
                for k in cols
            ), flush=True)


if __name__ == "__main__":
    main()
