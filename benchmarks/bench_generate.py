"""Time the engine's stages on the paper's scale.

Default: 1200 targets, 10 + 100 trajectories, full Table 1 model with
120 x 120 gravity, RK4 10 s, 24 h (models/paper.toml, sigma 1000 m).
Prints the wall time of targets, propagation, access, collects and write,
the instance's sizes and the peak memory.

    python benchmarks/bench_generate.py                 # nonlinear
    python benchmarks/bench_generate.py --linear        # STM ensemble
    python benchmarks/bench_generate.py --targets-csv \
        ../shared/data/landsat-samples/landsat_test_1200.csv
    python benchmarks/bench_generate.py --targets 16868   # every WRS-2 scene

Targets: a random subset of the WRS-2 land/coast scenes
(``tasking_opt.engine.targets.wrs2_targets``), or the list in ``--targets-csv``.
The machine's load matters: say what else ran.
"""

from __future__ import annotations

import argparse
import csv
import os
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

from tasking_opt.engine.generate import generate
from tasking_opt.engine.scenario import load_scenario
from tasking_opt.instance import Targets
from tasking_opt.io import write

ROOT = Path(__file__).resolve().parents[1]


def csv_targets(path: Path) -> Targets:
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    # the authors' lists repeat some scenes: keep each id once
    seen: dict[str, dict] = {}
    for r in rows:
        seen.setdefault(r["id"], r)
    rows = list(seen.values())
    return Targets(
        tuple(r["id"] for r in rows),
        np.array([float(r["lat"]) for r in rows]),
        np.array([float(r["lon"]) for r in rows]),
        np.zeros(len(rows)),
        np.array([float(r.get("reward") or 1) for r in rows]),
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", type=Path,
                    default=ROOT / "models" / "paper.toml")
    ap.add_argument("--case", default="sigma-1000m")
    ap.add_argument("--targets", type=int, default=1200)
    ap.add_argument("--targets-csv", type=Path)
    ap.add_argument("--horizon", type=float)
    ap.add_argument("--degree", type=int, help="gravity degree and order")
    ap.add_argument("--linear", action="store_true")
    ap.add_argument("--workers", type=int)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--keep", type=Path, metavar="STEM",
                    help="also write the instance to STEM.npz and "
                    "STEM.eval.npz, and time reading it back")
    args = ap.parse_args()

    over: dict = {"seed": args.seed}
    if args.horizon:
        over["horizon"] = args.horizon
    s = load_scenario(args.scenario, case=args.case, **over)
    if args.degree is not None:
        import tomllib

        fm = tomllib.loads(args.scenario.read_text())["force_model"]
        fm.update(gravity_degree=args.degree, gravity_order=args.degree,
                  stm_gravity_degree=min(args.degree,
                                         fm["stm_gravity_degree"]))
        s = load_scenario(args.scenario, case=args.case, force_model=fm,
                          **over)
    t0 = time.perf_counter()
    if args.targets_csv:
        targets, src = csv_targets(args.targets_csv), str(args.targets_csv)
    else:
        from tasking_opt.engine.targets import random_subset, wrs2_targets

        targets = random_subset(wrs2_targets(), args.targets, args.seed)
        src = "WRS-2 random subset"
    t_targets = time.perf_counter() - t0

    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    inst, ev = generate(s, targets=targets, linear=args.linear,
                        workers=args.workers, progress=False,
                        timings=timings)
    timings["targets"] = t_targets
    with tempfile.TemporaryDirectory() as d:
        t1 = time.perf_counter()
        write(inst, Path(d) / "i.npz")
        write(ev, Path(d) / "i.eval.npz")
        timings["write"] = time.perf_counter() - t1
        sizes = {p.name: p.stat().st_size for p in Path(d).iterdir()}
        size = sum(sizes.values())
    total = time.perf_counter() - t0 + t_targets

    f = s.force
    print(f"scenario {s.name} case {s.case}, {'linear' if args.linear else 'nonlinear'}"
          f" ensemble, {s.horizon / 3600:g} h, gravity {f.gravity_degree}x"
          f"{f.gravity_order} (STM {f.stm_gravity_degree}), {f.integrator} "
          f"{f.step:g} s, K={s.planning_scenarios} M={s.evaluation_scenarios}")
    print(f"targets: {len(targets)} ({src}); cores: {os.cpu_count()}; "
          f"load average before: {os.getloadavg()[0]:.1f}")
    for k in ("targets", "propagation", "access", "collects", "write"):
        print(f"  {k:12s} {timings.get(k, 0.0):8.1f} s")
    print(f"  {'total':12s} {total:8.1f} s")
    if args.keep:
        from tasking_opt.io import read_instance

        write(inst, args.keep.with_suffix(".npz"))
        write(ev, args.keep.with_suffix(".eval.npz"))
        t1 = time.perf_counter()
        back = read_instance(args.keep.with_suffix(".npz"))
        print(f"read back {args.keep.with_suffix('.npz')}: "
              f"{time.perf_counter() - t1:.1f} s, equal: {back == inst}")
        del back
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    child = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 2**20
    print(f"peak memory: main process {peak:.2f} GiB, largest propagation "
          f"worker {child:.2f} GiB; transition entries "
          f"{inst.transitions.num_entries:,} "
          f"({inst.transitions.num_entries / max(inst.num_collects, 1):.0f}"
          f" per collect)")
    wd = inst.windows.end - inst.windows.start
    print(f"windows {inst.num_windows} (mean {wd.mean():.1f} s), targets "
          f"with a window {np.unique(inst.windows.target).size}, collects "
          f"{inst.num_collects}, p mean {inst.p.mean():.3f}, files "
          f"{size / 1e6:.1f} MB (instance {sizes['i.npz'] / 2**30:.3f} GiB)")


if __name__ == "__main__":
    main()
