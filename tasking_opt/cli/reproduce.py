"""``tasking-opt reproduce paper|fleet -o DIR [--quick]``."""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from ..exceptions import InvalidScenarioError
from ..studies.reproduce import Study, run_study
from ._options import add_progress_flags, check_outputs


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce",
        help="reproduce the paper's study (Tables 3-4, Figures 1-2) or run "
        "the fleet study",
        description="paper: generate the paper's six test cases (600 and "
        "1200 WRS-2 targets x 1000, 2500, 5000 m position sigma; 10 planning "
        "and 100 evaluation trajectories, Table 1 force model, 24 h), run the "
        "paper's planners and ours, score every plan on the evaluation "
        "trajectories and write Tables 3-4 with the paper's numbers beside "
        "ours, the nominal-reward line, Figures 1-2 and more figures into "
        "DIR. fleet: a 4-satellite sun-synchronous fleet (Walker 4/4/0, "
        "500 km) over 600 WRS-2 targets for 24 h under the same three "
        "sigmas, K = 10 and K = 100 linearised planning and 100 held-out "
        "joint evaluation draws; the paper's planners, ours and the robust "
        "ones; table.md and figures. Resumable: finished instances and runs "
        "are reused.",
    )
    p.add_argument("study", choices=["paper", "fleet"], help="which study")
    p.add_argument("-o", "--output", type=Path, required=True,
                   help="output folder")
    p.add_argument("--quick", action="store_true",
                   help="a small version (paper: 100/200 targets, 6 h, "
                   "20x20 gravity, 40 evaluation trajectories, 30 s limits; "
                   "fleet: 150 targets, 6 h, 20x20 gravity, 40 evaluation "
                   "draws, 20 s limits)")
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    p.add_argument("--time-limit", type=float,
                   help="per solver run, s (paper: default 300, quick 30; "
                   "fleet: default 30, quick 20)")
    p.add_argument("--workers", type=int, help="local processes "
                   "(default: all cores)")
    add_progress_flags(p)
    p.set_defaults(func=run)


def _check(args: argparse.Namespace) -> None:
    """One line for a bad number, before any work."""
    if args.time_limit is not None and not args.time_limit > 0:
        raise InvalidScenarioError(
            f"--time-limit: must be > 0 s, got {args.time_limit:g}")
    if args.workers is not None and args.workers < 1:
        raise InvalidScenarioError(
            f"--workers: must be >= 1, got {args.workers}")
    if args.seed < 0:
        raise InvalidScenarioError(f"--seed: must be >= 0, got {args.seed}")


def run(args: argparse.Namespace) -> int:
    out = args.output
    _check(args)
    check_outputs([out / "results.csv", out / "results.md", out / "run.json"],
                  folders=[out, out / "plans"])
    if args.study == "fleet":
        from ..studies.fleet import FleetStudy, run_fleet_study

        fleet = FleetStudy.quick() if args.quick else FleetStudy()
        if args.time_limit is not None:
            fleet = replace(fleet, time_limit=args.time_limit)
        info = run_fleet_study(out, fleet, seed=args.seed,
                               workers=args.workers, progress=not args.quiet)
    else:
        study = Study.quick() if args.quick else Study()
        if args.time_limit is not None:
            study = replace(study, time_limit=args.time_limit)
        info = run_study(out, study, seed=args.seed, workers=args.workers,
                         progress=not args.quiet)
    for path in info["tables"].values():
        print(f"\n{Path(path).read_text()}")
    print("figures:")
    for f in info["figures"]:
        print(f"  {f}")
    print(f"total {info['timings_s']['total']:.0f} s; details in "
          f"{Path(args.output) / 'run.json'}")
    return 0
