"""The robust planners' targets on an engine-made day with K planning
scenarios: the scenario MILP with backups and the CVaR MILP (the target:
proven or a gap under 1 % in 120 s on 2 cores) and the MDP with scenario
memory, depth 3 (the target: 60 s), each scored on the day's evaluation
set.

The K-scenario day is the instance given with the same collects and K
linearised planning scenarios (``tasking_opt.engine.resample``), made once
and cached in ``--cache``; the evaluation set is the instance's own.

Usage::

    python benchmarks/bench_robust.py \\
        --instance runs/paper/instances/paper-1200t-sigma-1000m.npz \\
        --scenario models/paper.toml --case sigma-1000m --k 100 \\
        -o benchmarks/results/bench_robust.json

Timings are wall-clock on whatever machine runs it; run it idle.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from record import header, write

from tasking_opt.engine.resample import planning_ensemble, with_planning
from tasking_opt.engine.scenario import load_scenario
from tasking_opt.evaluate import score
from tasking_opt.io import read_evaluation, read_instance
from tasking_opt.io import write as write_file
from tasking_opt.solvers import solve

#: label -> (solver, options, time limit s)
CONFIGS: dict[str, tuple[str, dict[str, Any], float]] = {
    "milp expected": ("milp", {"objective": "expected"}, 120.0),
    "milp scenario + backups": (
        "milp", {"objective": "scenario", "max_collects_per_target": 2},
        120.0),
    "milp cvar10 + backups": (
        "milp", {"objective": "cvar", "cvar_alpha": 0.1,
                 "max_collects_per_target": 2}, 120.0),
    "milp cvar10 + backups, rounds on": (
        "milp", {"objective": "cvar", "cvar_alpha": 0.1,
                 "max_collects_per_target": 2, "risk_rounds": "on"}, 120.0),
    "mdp d=3 scenario memory": (
        "mdp", {"depth": 3, "max_collects_per_target": 2}, 60.0),
    # the study's robust rows as `tasking-opt reproduce paper` runs them
    # (its SolverSettings, 60 s; run with --threads 1 as the study does)
    "study milp strong, expected, K=100": (
        "milp", {"formulation": "strong", "objective": "expected"}, 60.0),
    "study milp scenario + backups, K=100": (
        "milp", {"formulation": "strong", "objective": "scenario",
                 "max_collects_per_target": 2}, 60.0),
    "study milp CVaR10 + backups, K=100": (
        "milp", {"formulation": "strong", "objective": "cvar",
                 "cvar_alpha": 0.1, "max_collects_per_target": 2}, 60.0),
    "study milp mean-risk lambda=1 + backups, K=100": (
        "milp", {"formulation": "strong", "objective": "mean-risk",
                 "cvar_alpha": 0.1, "risk_weight": 1.0,
                 "max_collects_per_target": 2}, 60.0),
}


def k_day(path: Path, scenario: str, case: str, k: int,
          cache: Path) -> tuple[Any, Any, float]:
    """The day with ``k`` linearised planning scenarios (cached), its
    evaluation set, and the seconds it took to make (0 if cached)."""
    inst = read_instance(path)
    ev = read_evaluation(path.with_name(path.stem + ".eval.npz"))
    out = cache / f"{path.stem}-k{k}.npz"
    ev_out = out.with_name(out.stem + ".eval.npz")
    if out.is_file() and ev_out.is_file():
        return read_instance(out), read_evaluation(ev_out), 0.0
    t0 = time.perf_counter()
    sc = load_scenario(scenario, case=case, seed=inst.meta.seed or 0,
                       planning_scenarios=k)
    feas = planning_ensemble(inst, sc, progress=False)
    new, new_ev = with_planning(inst, ev, feas, f"k{k}")
    write_file(new, out)
    write_file(new_ev, ev_out)
    return new, new_ev, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instance", required=True)
    ap.add_argument("--scenario", default="models/paper.toml")
    ap.add_argument("--case", default="sigma-1000m")
    ap.add_argument("--k", type=int, default=100)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--configs", nargs="*", default=list(CONFIGS))
    ap.add_argument("--cache", default="out/bench_robust",
                    help="folder for the K-scenario day")
    ap.add_argument("-o", "--output",
                    default="benchmarks/results/bench_robust.json")
    a = ap.parse_args()
    out = Path(a.output)
    cache = Path(a.cache)
    cache.mkdir(parents=True, exist_ok=True)
    inst, ev, made_s = k_day(Path(a.instance), a.scenario, a.case, a.k,
                             cache)
    rec = header("bench_robust")
    rec.update({"instance": Path(a.instance).name, "k": a.k,
                "collects": inst.num_collects, "make_k_day_s":
                round(made_s, 1), "rows": []})
    print(f"{Path(a.instance).name}: {inst.num_collects} collects, "
          f"K = {a.k} (made in {made_s:.0f} s)")
    for label in a.configs:
        solver, opts, limit = CONFIGS[label]
        t0 = time.process_time()
        res = solve(inst, solver=solver, time_limit=limit, seed=0,
                    threads=a.threads, **opts)
        cpu = time.process_time() - t0
        s = score(res.plan, inst, ev)
        row = {
            "planner": label, "solver": solver, "options": opts,
            "limit_s": limit, "termination": res.termination.value,
            "runtime_s": round(res.runtime, 1), "cpu_s": round(cpu, 1),
            "objective": round(res.objective, 3),
            "bound": None if res.bound is None else round(res.bound, 3),
            "gap_pct": None if res.gap is None else round(100 * res.gap, 3),
            "realised_mean": round(s.realised_mean, 2),
            "realised_sd": round(s.realised_sd, 2),
            "realised_cvar10": round(s.realised_cvar, 2),
            "planning_mean": round(s.expected, 3),
            "bound_source": res.details.get("bound_source"),
            "rounds": res.details.get("rounds"),
            "collects": len(res.plan),
            "capture_components": "component_runs" in res.details
            and opts.get("max_collects_per_target", 1) > 1,
        }
        rec["rows"].append(row)
        gap = "-" if row["gap_pct"] is None else f"{row['gap_pct']:.3f} %"
        print(f"{label:28s} {row['termination']:10s} {row['runtime_s']:6.1f}"
              f" s  objective {row['objective']:9.2f}  gap {gap:>9s}  "
              f"realised {row['realised_mean']:.1f} / sd "
              f"{row['realised_sd']:.1f} / CVaR10 {row['realised_cvar10']:.1f}",
              flush=True)
        write(out, rec)


if __name__ == "__main__":
    main()
