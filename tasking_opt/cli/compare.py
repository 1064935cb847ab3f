"""``tasking-opt compare INSTANCE... --solvers A,B``: solver comparison."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import Any

from ..exceptions import InvalidInstanceError, SolverError
from ..io import atomic_write, read_evaluation, read_instance
from ..studies.experiments import (
    RunSpec,
    evaluation_path_for,
    markdown_table,
    parse_solver_spec,
    run_grid,
)
from ._options import add_progress_flags, check_outputs
from ._table import table


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "compare",
        help="run solvers on instances, score on held-out scenarios",
        description="Run every solver on every instance, score each plan "
        "with the shared scorer on the evaluation scenarios and write one "
        "row per (instance, solver, settings) to DIR/results.csv (appended "
        "as runs finish; a rerun skips finished rows) and DIR/results.md; "
        "plans go to DIR/plans/. A solver spec is NAME[:KEY=VALUE...]"
        "[@LABEL], e.g. milp:formulation=strong:objective=scenario@milp-saa.",
    )
    p.add_argument("instance", nargs="+", help="instance .npz files")
    p.add_argument("--solvers", "-s", required=True,
                   help="comma-separated solver specs")
    p.add_argument("--evaluation", "-e", type=Path,
                   help="evaluation set (only with one instance; default: "
                   "X.eval.npz beside each X.npz)")
    p.add_argument("-o", "--output", type=Path, default=Path("results"),
                   help="output folder (default: results)")
    p.add_argument("--time-limit", type=float, help="per run, s")
    p.add_argument("--seed", type=int, default=0, help="solver seed")
    p.add_argument("--threads", type=int, help="backend threads per run")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: CPU count)")
    p.add_argument("--scheduler", help="Dask scheduler address, e.g. "
                   "tcp://10.0.0.5:8786 (default: local processes)")
    add_progress_flags(p)
    p.set_defaults(func=run)


def specs_from_args(args: argparse.Namespace) -> list[RunSpec]:
    if args.evaluation and len(args.instance) > 1:
        raise SolverError("--evaluation needs exactly one instance; with "
                          "several, each X.npz uses X.eval.npz beside it")
    solvers = [parse_solver_spec(s.strip())
               for s in args.solvers.split(",") if s.strip()]
    if not solvers:
        raise SolverError("--solvers names no solver")
    common: dict[str, Any] = {"seed": args.seed}
    if args.time_limit is not None:
        common["time_limit"] = args.time_limit
    if args.threads is not None:
        common["threads"] = args.threads
    labels = _labels(solvers)
    out = []
    for inst in args.instance:
        ev = args.evaluation or evaluation_path_for(inst)
        for (name, opts, _), label in zip(solvers, labels, strict=True):
            out.append(RunSpec(str(inst), None if ev is None else str(ev),
                               name, {**common, **opts}, label))
    return out


def _labels(solvers: list[tuple[str, dict[str, str], str]]) -> list[str]:
    """Each spec's label: its own, else its solver's name, else (where a
    solver comes twice) its spec text, so that rows and plan files of two
    settings of one solver stay apart; two specs of one label are refused.
    """
    count: dict[str, int] = {}
    for name, _, label in solvers:
        count[label or name] = count.get(label or name, 0) + 1
    out = []
    for name, opts, label in solvers:
        if not label and count[name] > 1 and opts:
            label = ":".join([name, *(f"{k}={v}" for k, v in opts.items())])
        out.append(label)
    seen: set[str] = set()
    for (name, _, _), label in zip(solvers, out, strict=True):
        shown = label or name
        if shown in seen:
            raise SolverError(f"--solvers names {shown!r} twice: give the "
                              "runs apart labels (SPEC@LABEL)")
        seen.add(shown)
    return out


def check_inputs(instance: str, evaluation: str | None) -> None:
    """Fail fast on a bad instance file or an evaluation set of another
    instance."""
    inst = read_instance(instance)
    if evaluation is not None:
        try:
            read_evaluation(evaluation).check_matches(inst)
        except InvalidInstanceError as exc:
            raise exc.with_file(exc.file or evaluation) from None


def run(args: argparse.Namespace) -> int:
    from ..solvers import get_solver, make_params

    specs = specs_from_args(args)
    for s in specs:  # fail fast on a bad solver name or option
        get_solver(s.solver)
        make_params(s.solver, **s.options)
    for inst, ev in {(s.instance, s.evaluation) for s in specs}:
        check_inputs(inst, ev)
    workers = args.workers or os.cpu_count() or 1
    out = args.output
    check_outputs([out / "results.csv", out / "results.md"],
                  folders=[out, out / "plans"],
                  inputs=[*args.instance, args.evaluation])
    out.mkdir(parents=True, exist_ok=True)

    def progress(i: int, total: int, row: dict[str, Any]) -> None:
        if args.quiet:
            return
        mean = row["realised_mean"]
        print(f"[{i}/{total}] {row['instance']} {row['label']}: "
              f"{row['status']}, {row['runtime']:.1f} s, nominal "
              f"{row['nominal']:.1f}, realised mean "
              f"{'-' if mean == '' else f'{mean:.1f}'}", flush=True)

    rows = run_grid(specs, out / "results.csv", plan_dir=out / "plans",
                    workers=workers, scheduler=args.scheduler,
                    progress=progress)
    with atomic_write(out / "results.md", "w") as fh:
        fh.write(markdown_table(rows) + "\n")

    def f(x: str, d: int = 1) -> str:
        return "-" if x in ("", None) else f"{float(x):.{d}f}"

    print(table(
        [(r["instance"], r["label"], r["status"], f(r["runtime"], 2),
          f(r["nominal"]), f(r["expected"]), f(r["realised_mean"]),
          f(r["realised_sd"]), f(r["bound"]),
          "-" if r["gap"] == "" else f"{100 * float(r['gap']):.2f}%")
         for r in rows],
        ["instance", "solver", "status", "time s", "nominal", "expected",
         "mean", "sd", "bound", "gap"],
    ))
    print(f"results: {out / 'results.csv'}, {out / 'results.md'}")
    return 0
