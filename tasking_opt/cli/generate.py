"""``tasking-opt generate SCENARIO.toml -o OUT``: make an instance and its
evaluation set with the orbit engine.

``-o out/paper-600`` writes ``out/paper-600.npz`` (the instance, what
planners see) and ``out/paper-600.eval.npz`` (the held-out evaluation
scenarios). The output paths are checked before the work starts, and the
two files are written all-or-nothing: either both are there or neither.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..engine.scenario import Scenario, load_scenario
from ..exceptions import InvalidScenarioError
from ..instance import EvaluationSet, Instance
from ..io import write_together
from ._options import add_ensemble_flags, add_progress_flags, check_outputs
from ._table import table

__all__ = ["add_parser", "output_paths", "run", "scenario_from_args"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "generate",
        help="make an instance + evaluation set from a scenario TOML",
        description="Propagate the nominal orbit and K + M sampled orbits, "
        "find every target's windows, and write the instance (OUT.npz) and "
        "its evaluation set (OUT.eval.npz).",
    )
    add_scenario_arguments(p)
    p.add_argument("-o", "--output", type=Path, required=True,
                   metavar="OUT", help="output stem: writes OUT.npz and "
                   "OUT.eval.npz (folders are created)")
    p.set_defaults(func=run)


def add_scenario_arguments(p: argparse.ArgumentParser, *,
                           scenario: bool = True) -> None:
    """Options shared by ``generate`` and ``run``."""
    if scenario:
        p.add_argument("scenario", type=Path, help="scenario .toml "
                       "(e.g. models/paper.toml)")
    p.add_argument("--case", help="named case of the scenario file, e.g. "
                   "sigma-1000m")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--targets", type=int, metavar="N",
                   help="number of targets, drawn by seed from the "
                   "scenario's target source")
    g.add_argument("--targets-file", type=Path, metavar="PATH",
                   help="CSV (id, lat, lon[, reward]) or GeoJSON points")
    p.add_argument("--seed", type=int, help="seed (default: the "
                   "scenario's)")
    add_ensemble_flags(p, linear=False)
    p.add_argument("--scheduler", metavar="ADDR",
                   help="Dask scheduler address for the propagation "
                   "(default: local processes)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local propagation processes (default: all cores)")
    add_progress_flags(p)


def scenario_from_args(args: argparse.Namespace,
                       path: Path | None = None) -> Scenario:
    """Load the scenario and apply the command-line overrides."""
    path = args.scenario if path is None else path
    over: dict[str, Any] = {}
    base = load_scenario(path, case=args.case)
    if args.seed is not None:
        if args.seed < 0:
            raise InvalidScenarioError(f"--seed: must be >= 0, got "
                                       f"{args.seed}")
        over["seed"] = args.seed
    if args.targets is not None:
        if args.targets < 1:
            raise InvalidScenarioError(f"--targets: must be >= 1, got "
                                       f"{args.targets}")
        src = base.targets
        tab: dict[str, Any] = {"source": src.source, "count": args.targets}
        if src.path is not None:
            tab["path"] = str(Path(src.path).resolve())
        over["targets"] = tab
    if args.targets_file is not None:
        if not args.targets_file.is_file():
            raise InvalidScenarioError(
                f"{args.targets_file}: file: does not exist")
        over["targets"] = {"source": "file",
                           "path": str(args.targets_file.resolve())}
    if args.workers is not None and args.workers < 1:
        raise InvalidScenarioError(f"--workers: must be >= 1, got "
                                   f"{args.workers}")
    return load_scenario(path, case=args.case, **over) if over else base


def output_paths(stem: Path) -> tuple[Path, Path]:
    """``(OUT.npz, OUT.eval.npz)`` of an output stem (``.npz`` stripped).

    Examples
    --------
    >>> [str(p) for p in output_paths(Path("out/paper-600.npz"))]
    ['out/paper-600.npz', 'out/paper-600.eval.npz']
    """
    name = stem.name[:-4] if stem.name.endswith(".npz") else stem.name
    return stem.with_name(f"{name}.npz"), stem.with_name(f"{name}.eval.npz")


def summary_rows(inst: Instance, ev: EvaluationSet,
                 timings: dict[str, float]) -> list[tuple[str, object]]:
    w = inst.windows
    dur = w.end - w.start
    rows: list[tuple[str, object]] = [
        ("name", inst.name),
        ("targets / with a window",
         f"{inst.num_targets} / {np.unique(w.target).size}"),
        ("windows", inst.num_windows),
        ("mean window duration",
         f"{dur.mean():.1f} s" if dur.size else "-"),
        ("collects", inst.num_collects),
        ("planning / evaluation scenarios",
         f"{inst.num_scenarios} / {ev.num_scenarios}"),
        ("p(collect) mean", f"{inst.p.mean():.3f}" if inst.num_collects
         else "-"),
    ]
    rows += [(f"time: {k}", f"{v:.1f} s") for k, v in timings.items()]
    return rows


def run(args: argparse.Namespace) -> int:
    from ..engine.generate import generate

    scenario = scenario_from_args(args)
    inst_path, eval_path = output_paths(args.output)
    check_outputs([inst_path, eval_path],
                  inputs=[args.scenario, args.targets_file])
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    inst, ev = generate(scenario, linear=args.linear,
                        scheduler=args.scheduler, workers=args.workers,
                        progress=not args.quiet, timings=timings)
    inst_path.parent.mkdir(parents=True, exist_ok=True)
    t1 = time.perf_counter()
    write_together([(inst, inst_path), (ev, eval_path)])
    timings["write"] = time.perf_counter() - t1
    timings["total"] = time.perf_counter() - t0
    print(table(summary_rows(inst, ev, timings)))
    print(f"wrote {inst_path} and {eval_path}")
    return 0
