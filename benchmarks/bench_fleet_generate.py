"""Generation time and memory of a fleet: one part per satellite.

Usage: python benchmarks/bench_fleet_generate.py [--scenario models/fleet-walker.toml]
       [--targets 5000] [--planning 10] [--evaluation 100]
       [--planning-ensemble linear] [--evaluation-ensemble linear]
       [--workers 2] [--satellites N]
       [-o benchmarks/results/bench_fleet_generate.json]

Runs :func:`tasking_opt.engine.fleet_generate.generate_parts` (every
satellite's single-satellite instance and evaluation set over the common
targets, the full-model propagations of all satellites on one pool) and
records the wall time of each stage summed over the fleet (over the
workers' processes when whole satellites go to them, so the stages may
add up to more than the total), the total, the peak resident memory of
this process and of the largest worker process (``ru_maxrss``), and per
satellite the windows, collects, transition entries and mean p(collect).
``--satellites N`` keeps the first N satellites of the scenario.
"""

from __future__ import annotations

import argparse
import dataclasses
import resource
import time
from pathlib import Path

from record import header, write

from tasking_opt.engine.fleet_generate import generate_parts
from tasking_opt.engine.scenario import load_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", type=Path,
                    default=Path("models/fleet-walker.toml"))
    ap.add_argument("--targets", type=int, default=5000)
    ap.add_argument("--planning", type=int, default=10)
    ap.add_argument("--evaluation", type=int, default=100)
    ap.add_argument("--planning-ensemble", default="linear",
                    choices=("linear", "monte-carlo"))
    ap.add_argument("--evaluation-ensemble", default="linear",
                    choices=("linear", "monte-carlo"))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--satellites", type=int, default=None)
    ap.add_argument("-o", "--output", type=Path,
                    default=Path("benchmarks/results/bench_fleet_generate"
                                 ".json"))
    args = ap.parse_args()
    rec = header("fleet_generate")
    base = load_scenario(args.scenario)
    s = load_scenario(args.scenario, planning_scenarios=args.planning,
                      evaluation_scenarios=args.evaluation,
                      targets={"source": base.targets.source,
                               "count": args.targets})
    if args.satellites is not None:
        s = dataclasses.replace(s, satellites=s.satellites[:args.satellites])
    rec["settings"] = {
        "scenario": str(args.scenario), "satellites": len(s.satellites),
        "targets": args.targets, "planning": args.planning,
        "evaluation": args.evaluation, "horizon_h": s.horizon / 3600.0,
        "planning_ensemble": args.planning_ensemble,
        "evaluation_ensemble": args.evaluation_ensemble,
        "workers": args.workers, "gravity_degree": s.force.gravity_degree}
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    parts = generate_parts(
        s, linear=args.planning_ensemble == "linear",
        evaluation_linear=args.evaluation_ensemble == "linear",
        workers=args.workers, progress=False, timings=timings)
    total = time.perf_counter() - t0
    rec["seconds"] = {k: round(v, 1) for k, v in timings.items()}
    rec["seconds"]["total"] = round(total, 1)
    rec["peak_rss_gib"] = round(
        resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20, 2)
    rec["peak_rss_largest_worker_gib"] = round(
        resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 2**20, 2)
    rec["parts"] = [{
        "satellite": inst.meta.scenario["satellite"],
        "windows": inst.num_windows, "collects": inst.num_collects,
        "transition_entries": int(inst.transitions.num_entries),
        "p_mean": round(float(inst.p.mean()), 4) if inst.num_collects
        else None} for inst, _ in parts]
    print(rec["seconds"], rec["peak_rss_gib"], "GiB,",
          rec["peak_rss_largest_worker_gib"], "GiB in the largest worker")
    for p in rec["parts"]:
        print(p)
    write(args.output, rec)


if __name__ == "__main__":
    main()
