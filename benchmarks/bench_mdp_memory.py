"""Forward search with scenario memory (backup collects): time and value.

The engine-made 1200-target day at 1000 m with K = 100 planning scenarios
(the linearised ensemble), ``mdp depth=3`` with ``max_collects_per_target``
1 (the paper's MDP, no memory), 2 and 3. Prints and records the runtime,
the planning mean (the scorer's scenario objective) and, where the
evaluation set is beside the instance, the realised mean / sd.

The instance:

    sed 's/^planning_scenarios = 10 .*/planning_scenarios = 100/' \\
        models/paper.toml > /tmp/paper-k100.toml
    tasking-opt generate /tmp/paper-k100.toml --case sigma-1000m \\
        --targets 1200 --seed 0 --linear -q -o /work/inst/paper-1200t-1000m-k100

    python benchmarks/bench_mdp_memory.py [--instance PATH] [--m 1,2,3]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from record import header, write

from tasking_opt.evaluate import score
from tasking_opt.io import read_evaluation, read_instance
from tasking_opt.solvers import solve

OUT = Path(__file__).parent / "results" / "bench_mdp_memory.json"
DEFAULT = Path("/work/inst/paper-1200t-1000m-k100.npz")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instance", type=Path, default=DEFAULT)
    ap.add_argument("--m", default="1,2,3", help="max_collects_per_target "
                    "values, comma-separated")
    ap.add_argument("--depth", type=int, default=3)
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    rec = header("bench_mdp_memory")
    inst = read_instance(args.instance)
    ev_path = Path(str(args.instance).removesuffix(".npz") + ".eval.npz")
    ev = read_evaluation(ev_path) if ev_path.exists() else None
    print(f"{args.instance}: {inst.num_targets} targets, "
          f"{inst.num_collects} collects, K = {inst.num_scenarios}")
    solve(inst, "mdp", depth=1)  # compiled kernels in memory first
    rows = []
    for m in (int(x) for x in args.m.split(",")):
        t = time.perf_counter()
        c = time.process_time()
        res = solve(inst, "mdp", depth=args.depth,
                    max_collects_per_target=m)
        wall, cpu = time.perf_counter() - t, time.process_time() - c
        s = score(res.plan, inst, ev)
        counts = np.bincount(inst.collects.target[res.plan.collects])
        row = {"m": m, "depth": args.depth, "wall_s": round(wall, 2),
               "cpu_s": round(cpu, 2), "collects": len(res.plan),
               "targets_with_backups": int((counts > 1).sum()),
               "planning_mean": round(s.planning_mean, 3),
               "expected_first_collects": round(s.expected, 3),
               "nominal": s.nominal,
               "tree_states": res.details.get("tree_states")}
        if ev is not None:
            row.update({"realised_mean": round(s.realised_mean, 2),
                        "realised_sd": round(s.realised_sd, 2)})
        rows.append(row)
        print(f"m={m}: {wall:6.1f} s ({cpu:.1f} CPU s), {len(res.plan)} "
              f"collects, {row['targets_with_backups']} targets with "
              f"backups, planning mean {s.planning_mean:.2f}"
              + (f", realised {s.realised_mean:.1f} / {s.realised_sd:.1f}"
                 if ev is not None else ""), flush=True)
    rec.update({"instance": str(args.instance),
                "targets": inst.num_targets,
                "collects": inst.num_collects,
                "planning_scenarios": inst.num_scenarios, "rows": rows})
    write(args.out, rec)


if __name__ == "__main__":
    main()
