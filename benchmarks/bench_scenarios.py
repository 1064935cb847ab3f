"""Generation time by the number of planning scenarios K: full
propagation against the linearised (STM) ensemble.

The paper case: models/paper.toml, ``sigma-1000m``, 1200 WRS-2 targets,
24 h, 120 x 120 gravity, RK4 10 s, seed 0. Each run makes the nominal, K
planning trajectories and ``--evaluation`` (default 1, the fewest a
scenario allows) evaluation trajectories, finds the windows and builds the
instance; the targets are drawn once beforehand, so the land-mask read is
not timed. Prints one line per run and writes the record (machine,
versions, command, every run's stage times) after each run, so a stopped
run keeps what it measured.

    python benchmarks/bench_scenarios.py -o benchmarks/results/bench_scenarios.json
    python benchmarks/bench_scenarios.py --methods linear --ks 10 30 100 300 1000

Timings are wall-clock with ``--workers`` propagation processes (default:
all cores); the load average at the start is recorded; run it idle.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from record import header, write

from tasking_opt.engine.generate import generate, load_targets
from tasking_opt.engine.orbit.initial import scenario_streams
from tasking_opt.engine.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ks", type=int, nargs="+", default=[10, 30, 100, 300])
    ap.add_argument("--methods", nargs="+", default=["nonlinear", "linear"],
                    choices=["nonlinear", "linear"])
    ap.add_argument("--case", default="sigma-1000m")
    ap.add_argument("--targets", type=int, default=1200)
    ap.add_argument("--evaluation", type=int, default=1,
                    help="evaluation trajectories per run (default 1)")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("-o", "--output", type=Path)
    args = ap.parse_args(argv)

    record: dict[str, Any] = header(
        "bench_scenarios.py: generation time by planning scenarios K, "
        "nonlinear vs linearised")
    record["settings"] = {"scenario": "models/paper.toml", "case": args.case,
                          "targets": args.targets, "seed": args.seed,
                          "evaluation_scenarios": args.evaluation,
                          "workers": args.workers}
    record["runs"] = []
    base = load_scenario(ROOT / "models" / "paper.toml", case=args.case,
                         seed=args.seed,
                         targets={"source": "wrs2", "count": args.targets})
    _, _, target_ss = scenario_streams(args.seed)
    targets = load_targets(base, target_ss)
    print(f"{'method':>10} {'K':>5} {'total s':>9} {'propag. s':>9} "
          f"{'access s':>9} {'collects s':>10} {'mean p':>7}")
    for method in args.methods:
        for k in args.ks:
            sc = base.replace(planning_scenarios=k,
                              evaluation_scenarios=args.evaluation)
            timings: dict[str, float] = {}
            t0 = time.perf_counter()
            inst, _ = generate(sc, targets=targets,
                               linear=method == "linear",
                               workers=args.workers, progress=False,
                               timings=timings)
            total = time.perf_counter() - t0
            run = {"method": method, "k": k, "total_s": round(total, 2),
                   **{f"{s}_s": round(v, 2) for s, v in timings.items()},
                   "collects": inst.num_collects,
                   "mean_p": round(float(inst.p.mean()), 5)}
            record["runs"].append(run)
            print(f"{method:>10} {k:>5} {total:9.1f} "
                  f"{timings['propagation']:9.1f} {timings['access']:9.1f} "
                  f"{timings['collects']:10.1f} {run['mean_p']:7.4f}",
                  flush=True)
            if args.output:
                write(args.output, record)
    return 0


if __name__ == "__main__":
    sys.exit(main())
