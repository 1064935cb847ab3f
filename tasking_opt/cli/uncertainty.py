"""``tasking-opt uncertainty SCENARIO.toml -o DIR``: the paper's Figures 1
and 2, window start-time spread against time since epoch for each
uncertainty case of the scenario file.

Writes ``DIR/start_spread.csv``, ``DIR/start_spread_windows.csv``,
``DIR/figure1.png`` and ``DIR/figure2.png`` and prints the spread at the
end of the horizon beside the paper's read-off values.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from ..exceptions import InvalidScenarioError
from ._options import add_ensemble_flags, add_progress_flags, check_outputs
from ._table import table

__all__ = ["add_parser", "run"]

#: What ``write_study`` puts into the output folder.
OUTPUT_FILES = ("start_spread.csv", "start_spread_windows.csv",
                "figure1.png", "figure2.png")


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "uncertainty",
        help="window start-time spread per uncertainty case (paper "
        "Figures 1-2)",
        description="Sample orbits for each uncertainty case, find every "
        "target's windows, and plot the sd of window start times against "
        "hours since epoch (and over the mean window duration).",
    )
    p.add_argument("scenario", type=Path,
                   help="scenario .toml with [cases.*] (models/paper.toml)")
    p.add_argument("-o", "--output", type=Path, required=True,
                   metavar="DIR", help="output folder (created)")
    p.add_argument("--cases", nargs="+", metavar="CASE",
                   help="cases to run (default: all of the file's)")
    p.add_argument("--targets", type=int, default=600, metavar="N",
                   help="targets drawn from the scenario's source "
                   "(default: 600, the paper's)")
    p.add_argument("--samples", type=int, metavar="M",
                   help="sampled trajectories per case (default: the "
                   "scenario's evaluation count)")
    p.add_argument("--seed", type=int, help="seed (default: the "
                   "scenario's)")
    add_ensemble_flags(p, linear=True)
    p.add_argument("--workers", type=int, metavar="N",
                   help="processes for --nonlinear (default: all cores)")
    p.add_argument("--bin-hours", type=float, default=1.0, metavar="H",
                   help="width of the time bins, h (default: 1)")
    add_progress_flags(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from ..engine.scenario import load_scenario
    from ..studies.paper import FIGURE1_SD_24H, FIGURE2_RATIO_24H
    from ..studies.spread import case_binned, spread_study, write_study

    for name in ("targets", "samples", "workers"):
        v = getattr(args, name)
        if v is not None and v < (2 if name == "samples" else 1):
            raise InvalidScenarioError(f"--{name}: too small ({v})")
    if args.seed is not None and args.seed < 0:
        raise InvalidScenarioError(f"--seed: must be >= 0, got {args.seed}")
    if not args.bin_hours > 0:
        raise InvalidScenarioError("--bin-hours: must be > 0")
    base = load_scenario(args.scenario)
    check_outputs([args.output / f for f in OUTPUT_FILES],
                  folders=[args.output], inputs=[args.scenario])
    for c in args.cases or ():
        if c not in base.cases:
            known = ", ".join(base.cases) or "none"
            raise InvalidScenarioError(
                f"{args.scenario}: case: no case {c!r} (known: {known})")
    t0 = time.perf_counter()
    results = spread_study(
        args.scenario, cases=args.cases, targets=args.targets,
        samples=args.samples, seed=args.seed, linear=args.linear,
        workers=args.workers, progress=not args.quiet,
    )
    paths = write_study(results, args.output, base.horizon, args.bin_hours)
    rows: list[tuple[str, object]] = []
    for r in results:
        # the statistic the case names, as in the CSV and the figures
        _, sd, _ = case_binned(r, base.horizon, args.bin_hours)
        good = sd[np.isfinite(sd)]
        last = float(good[-1]) if good.size else math.nan
        p1 = next((v for s, v in FIGURE1_SD_24H.items()
                   if math.isclose(r.sigma, s, rel_tol=0.01)), None)
        p2 = next((v for s, v in FIGURE2_RATIO_24H.items()
                   if math.isclose(r.sigma, s, rel_tol=0.01)), None)
        paper = "" if p1 is None else f" (paper at 24 h: {p1:g} s"
        paper += "" if p2 is None else f", ratio {p2:g}"
        paper += ")" if paper else ""
        rows.append((
            f"{r.case}: sd / ratio at {base.horizon / 3600:g} h",
            f"{last:.3g} s / {last / r.mean_duration:.3g}{paper}",
        ))
    r0 = results[0]
    rows += [
        ("targets / with a window",
         f"{r0.num_targets} / {r0.targets_with_window}"),
        ("nominal windows (complete in all samples)",
         f"{len(r0.spread)} ({int(r0.spread.complete.sum())})"),
        ("mean window duration", f"{r0.mean_duration:.1f} s"),
        ("samples per case", r0.spread.num_samples),
        ("ensemble", "linearised (STM)" if args.linear else "nonlinear"),
        ("time", f"{time.perf_counter() - t0:.1f} s"),
    ]
    print(table(rows))
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0
