"""Speed and quality of the graph and MDP planners on synthetic days.

Runs each configuration on ``random_instance(N, horizon=86400)`` (1200
targets is shaped like the paper's 1200-target case: ~27k collects) and on
any instance files given with ``--instance``, and prints one row per run
beside the paper's runtimes (Tables 3-4: 600 targets graph 238 s, MDP
77 s; 1200 targets graph 34,377 s, MDP 390 s; their machine, Julia).

Usage::

    python benchmarks/bench_graph_mdp.py                    # 1200 targets
    python benchmarks/bench_graph_mdp.py --targets 1200 5000 17000 \\
        --configs graph-lagrangian mdp-depth3 --time-limit 600
    python benchmarks/bench_graph_mdp.py --instance instances/x.npz

Timings are wall-clock on whatever machine runs it; run it on an idle machine.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import Any

import numpy as np

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.evaluate import score
from tasking_opt.solvers import solve
from tasking_opt.solvers.graph import DagArrays, collect_weights, reduced_dag
from tasking_opt.solvers.graph.longest import longest_path, longest_path_nx

# name -> (solver, options)
CONFIGS: dict[str, tuple[str, dict[str, Any]]] = {
    "graph-paper": ("graph", {"method": "paper"}),
    "graph-paper-nominal": ("graph", {"method": "paper",
                                      "weights": "nominal"}),
    "graph-lagrangian": ("graph", {"method": "lagrangian"}),
    "graph-lagrangian-ng": ("graph", {"method": "lagrangian",
                                      "relaxation": "ng"}),
    "mdp-depth1": ("mdp", {"depth": 1}),
    "mdp-depth2": ("mdp", {"depth": 2}),
    "mdp-depth3": ("mdp", {"depth": 3}),
    "mdp-depth4": ("mdp", {"depth": 4}),
    "mdp-depth3-b8": ("mdp", {"depth": 3, "breadth": 8}),
    "mdp-semi-markov": ("mdp", {"depth": 3, "semi_markov": True,
                                "discount": 0.995}),
    "mcts": ("mcts", {"iterations": 64}),
    "greedy": ("greedy", {"rule": "probability"}),
}
DEFAULT = ["graph-paper", "graph-lagrangian", "mdp-depth1", "mdp-depth3",
           "mdp-depth4", "mcts", "greedy"]
# the paper's runtimes, s (Tables 3-4, 1000 m case)
PAPER = {(600, "graph"): 238.0, (600, "mdp"): 77.0,
         (1200, "graph"): 34377.0, (1200, "mdp"): 390.0}


def dag_figures(inst: Any) -> None:
    """Edge counts and one longest path by the own DP and by networkx."""
    t0 = time.perf_counter()
    dag = reduced_dag(inst.transitions)
    t_dag = time.perf_counter() - t0
    w = collect_weights(inst, "expected")
    arrays = DagArrays(inst.transitions, inst.collects.start)
    longest_path(arrays, w)  # the first call loads the compiled DP
    t0 = time.perf_counter()
    v_np, _ = longest_path(arrays, w)
    t_np = time.perf_counter() - t0
    line = (f"  reduced DAG: {dag.num_nodes:,} nodes, {dag.num_edges:,} "
            f"edges vs {dag.num_full_pairs:,} transition pairs "
            f"({dag.num_full_pairs / max(dag.num_edges, 1):,.0f}x fewer); "
            f"built in {t_dag:.3f} s\n"
            f"  one longest path: own DP {t_np:.3f} s")
    if inst.num_collects <= 150_000:
        t0 = time.perf_counter()
        v_nx, _ = longest_path_nx(inst.transitions, w, dag)
        t_nx = time.perf_counter() - t0
        assert math.isclose(v_np, v_nx, rel_tol=1e-9, abs_tol=1e-9)
        line += f", networkx dag_longest_path {t_nx:.2f} s (same value)"
    print(line, flush=True)


def run(inst: Any, ev: Any, name: str, time_limit: float) -> dict:
    solver, opts = CONFIGS[name]
    kw = dict(opts)
    if math.isfinite(time_limit):
        kw["time_limit"] = time_limit
    t0 = time.perf_counter()
    try:
        res = solve(inst, solver, **kw)
    except Exception as exc:  # report and go on with the next one
        return {"config": name, "error": f"{type(exc).__name__}: {exc}"}
    wall = time.perf_counter() - t0
    s = score(res.plan, inst, ev) if ev is not None else None
    return {
        "config": name, "solver": solver, "wall": wall,
        "termination": res.termination.value,
        "objective": res.objective, "kind": res.objective_kind,
        "bound": res.bound, "gap": res.gap,
        "nominal": res.score.nominal, "expected": res.score.expected,
        "collects": len(res.plan),
        "mean": None if s is None else s.realised_mean,
        "sd": None if s is None else s.realised_sd,
    }


def _f(v: float | None, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def table(rows: list[dict], targets: int) -> str:
    head = (f"{'config':<20} {'time s':>8} {'paper s':>8} {'nominal':>8} "
            f"{'expected':>9} {'bound':>9} {'gap %':>6} {'real.mean':>9} "
            f"{'sd':>6} {'n':>5}  stop")
    out = [head, "-" * len(head)]
    for r in rows:
        if "error" in r:
            out.append(f"{r['config']:<20} error: {r['error']}")
            continue
        paper = PAPER.get((targets, r["solver"]))
        out.append(
            f"{r['config']:<20} {r['wall']:>8.2f} {_f(paper, '8.0f'):>8} "
            f"{r['nominal']:>8.1f} {r['expected']:>9.1f} "
            f"{_f(r['bound'], '9.1f'):>9} "
            f"{_f(None if r['gap'] is None else 100 * r['gap'], '6.2f'):>6} "
            f"{_f(r['mean'], '9.1f'):>9} {_f(r['sd'], '6.1f'):>6} "
            f"{r['collects']:>5}  {r['termination']}")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--targets", type=int, nargs="*", default=[1200],
                    help="synthetic day sizes (none: only --instance)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--configs", nargs="+", default=DEFAULT,
                    choices=sorted(CONFIGS))
    ap.add_argument("--instance", nargs="*", default=[],
                    help="instance .npz files (evaluation set beside them "
                    "as <name>.eval.npz, if present)")
    ap.add_argument("--time-limit", type=float, default=math.inf)
    args = ap.parse_args(argv)

    cases: list[tuple[str, Any, Any, int]] = []
    for nt in args.targets:
        cases.append((f"random_instance({nt}, horizon=86400, "
                      f"seed={args.seed})", None, None, nt))
    for path in args.instance:
        cases.append((path, None, None, 0))
    for label, _, _, nt in cases:
        t0 = time.perf_counter()
        if nt:
            inst, ev = random_instance(nt, horizon=86400.0, seed=args.seed)
        else:
            from pathlib import Path

            from tasking_opt.io import read_evaluation, read_instance
            inst = read_instance(label)
            evp = Path(label).with_suffix("").with_suffix(".eval.npz")
            ev = read_evaluation(evp) if evp.exists() else None
            nt = inst.num_targets
        print(f"\n{label}: {inst.num_targets} targets, {inst.num_windows} "
              f"windows, {inst.num_collects:,} collects, mean p "
              f"{np.mean(inst.p):.3f} (made in "
              f"{time.perf_counter() - t0:.1f} s)", flush=True)
        dag_figures(inst)
        rows = []
        for name in args.configs:
            rows.append(run(inst, ev, name, args.time_limit))
            print(f"  done {name}", file=sys.stderr, flush=True)
        print(table(rows, nt), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
