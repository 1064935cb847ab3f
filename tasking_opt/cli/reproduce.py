"""``tasking-opt reproduce paper -o DIR [--quick]``."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..studies.reproduce import Study, run_study
from ._options import add_progress_flags, check_outputs


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce",
        help="reproduce the paper's study (Tables 3-4, Figures 1-2)",
        description="Generate the paper's six test cases (600 and 1200 "
        "WRS-2 targets x 1000, 2500, 5000 m position sigma; 10 planning and "
        "100 evaluation trajectories, Table 1 force model, 24 h), run the "
        "paper's planners and ours, score every plan on the evaluation "
        "trajectories and write Tables 3-4 with the paper's numbers beside "
        "ours, the nominal-reward line, Figures 1-2 and more figures into "
        "DIR. Resumable: finished instances and runs are reused.",
    )
    p.add_argument("study", choices=["paper"], help="which study")
    p.add_argument("-o", "--output", type=Path, required=True,
                   help="output folder")
    p.add_argument("--quick", action="store_true",
                   help="a small version (100/200 targets, 6 h, 20x20 "
                   "gravity, 40 evaluation trajectories, 30 s limits)")
    p.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    p.add_argument("--time-limit", type=float,
                   help="per solver run, s (default 300; quick 30)")
    p.add_argument("--workers", type=int, help="local processes "
                   "(default: all cores)")
    add_progress_flags(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    out = args.output
    check_outputs([out / "results.csv", out / "results.md", out / "run.json"],
                  folders=[out, out / "plans"])
    study = Study.quick() if args.quick else Study()
    if args.time_limit is not None:
        from dataclasses import replace

        study = replace(study, time_limit=args.time_limit)
    info = run_study(args.output, study, seed=args.seed,
                     workers=args.workers, progress=not args.quiet)
    for path in info["tables"].values():
        print(f"\n{Path(path).read_text()}")
    print("figures:")
    for f in info["figures"]:
        print(f"  {f}")
    print(f"total {info['timings_s']['total']:.0f} s; details in "
          f"{Path(args.output) / 'run.json'}")
    return 0
