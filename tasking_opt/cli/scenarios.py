"""``tasking-opt scenarios SCENARIO.toml --targets N --k 10 30 100 300 -o
DIR``: realised reward against the number of planning scenarios K.

Makes one instance with the largest K (linearised planning scenarios,
fully propagated evaluation scenarios by default; an instance ``.npz``
instead of a TOML skips the generation), runs every planner on its first K
scenarios for each K and scores each plan on the same evaluation set.
Writes ``DIR/scenario_count.csv`` (rewritten after every run, so a rerun
resumes), ``DIR/scenario_count.md`` and ``DIR/scenario_count.png``; the
generated instance is kept as ``DIR/instance.npz`` (+ ``.eval.npz``).
"""

from __future__ import annotations

import argparse
import csv
import io
from pathlib import Path
from typing import Any

from ..exceptions import InvalidInstanceError, SolverError
from ..io import atomic_write, read_evaluation, read_instance
from ..studies.experiments import evaluation_path_for, parse_solver_spec
from ..studies.scenario_count import (
    COLUMNS,
    Planner,
    scenario_count_figure,
    scenario_count_rows,
    scenario_count_study,
)
from ._options import add_ensemble_flags, add_progress_flags, check_outputs
from ._table import table

__all__ = ["DEFAULT_PLANNERS", "add_parser", "run"]

#: The robust planners the study is for (issue 21).
DEFAULT_PLANNERS = (
    "milp:objective=scenario:max_collects_per_target=2@scenario MILP (backups)"
    ",milp:objective=cvar:cvar_alpha=0.1@CVaR MILP")
FILES = ("scenario_count.csv", "scenario_count.md", "scenario_count.png")


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "scenarios",
        help="realised reward against the number of planning scenarios K",
        description="Generate one instance with the largest K (linearised "
        "planning scenarios, fully propagated evaluation ones), run the "
        "planners on its first K scenarios for each K, and score every "
        "plan on the same held-out evaluation set. Writes DIR/"
        "scenario_count.csv, .md and .png. A planner is NAME[:KEY=VALUE"
        "...][@LABEL], as for compare.",
    )
    p.add_argument("source", type=Path, help="scenario .toml (e.g. "
                   "models/paper.toml), or an instance .npz with enough "
                   "planning scenarios")
    p.add_argument("--case", help="named case of the scenario, e.g. "
                   "sigma-1000m")
    p.add_argument("--targets", type=int, metavar="N", default=None,
                   help="targets drawn from the scenario's source "
                   "(default: the scenario's count)")
    p.add_argument("--k", type=int, nargs="+", default=[10, 30, 100, 300],
                   metavar="K", help="planning scenario counts (default: "
                   "10 30 100 300)")
    p.add_argument("--planners", "-s", default=DEFAULT_PLANNERS,
                   help="comma-separated solver specs (default: the "
                   "scenario MILP with backup collects and the CVaR MILP)")
    p.add_argument("--evaluation", "-e", type=Path, help="evaluation set "
                   "of an instance source (default: X.eval.npz beside it)")
    # the planning scenarios' ensemble; the evaluation ones are always
    # propagated in full
    add_ensemble_flags(p, linear=True)
    p.add_argument("--time-limit", type=float, default=120.0,
                   help="per run, s (default 120)")
    p.add_argument("--seed", type=int, default=0,
                   help="scenario and solver seed (default 0)")
    p.add_argument("--threads", type=int, default=1,
                   help="solver threads per run (default 1)")
    p.add_argument("--workers", type=int, metavar="N",
                   help="propagation processes (default: all cores)")
    p.add_argument("-o", "--output", type=Path, required=True,
                   metavar="DIR", help="output folder (created)")
    add_progress_flags(p)
    p.set_defaults(func=run)


def planners_from_spec(text: str) -> list[Planner]:
    """Planners of a comma-separated spec list; options are checked here
    (an unknown solver or option fails before any work)."""
    from ..solvers import get_solver, make_params

    out = []
    for part in (s.strip() for s in text.split(",")):
        if not part:
            continue
        name, opts, label = parse_solver_spec(part)
        get_solver(name)
        make_params(name, **opts)
        out.append(Planner(label or part.partition("@")[0], name, opts))
    if not out:
        raise SolverError("--planners names no solver")
    return out


def _read_done(path: Path) -> list[dict[str, Any]]:
    if not path.is_file():
        return []
    with path.open(newline="") as fh:
        return [r for r in csv.DictReader(fh) if r.get("num_evaluation")]


def _csv_text(rows: list[dict[str, Any]]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=COLUMNS)
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def _f(x: Any, d: int = 1) -> str:
    return "-" if x in ("", None) else f"{float(x):,.{d}f}"


def _table_rows(rows: list[dict[str, Any]]) -> list[tuple[str, ...]]:
    return [(str(r["k"]), str(r["label"]), str(r["status"]),
             _f(r["runtime"]), _f(r["planning_mean"]),
             _f(r["realised_mean"]), _f(r["realised_sd"]),
             _f(r["realised_cvar"]), str(r["collects"])) for r in rows]


HEAD = ["K", "planner", "status", "time s", "in-sample mean",
        "realised mean", "sd", "CVaR 10%", "collects"]


def run(args: argparse.Namespace) -> int:
    planners = planners_from_spec(args.planners)
    ks = sorted(set(args.k))
    if ks[0] < 1:
        raise InvalidInstanceError("--k", f"must be >= 1, got {ks[0]}")
    if args.targets is not None and args.targets < 1:
        raise InvalidInstanceError("--targets",
                                   f"must be >= 1, got {args.targets}")
    out: Path = args.output
    is_instance = args.source.name.endswith(".npz")
    ev_path = None
    if is_instance:
        ev_path = args.evaluation or evaluation_path_for(args.source)
        if ev_path is None:
            raise InvalidInstanceError(
                "evaluation", "no evaluation set beside the instance; give "
                "--evaluation FILE", str(args.source))
    check_outputs([out / f for f in FILES]
                  + ([] if is_instance else
                     [out / "instance.npz", out / "instance.eval.npz"]),
                  folders=[out], inputs=[args.source, ev_path])
    if is_instance:  # read and check before anything is written
        inst = read_instance(args.source)
        ev = read_evaluation(ev_path)  # type: ignore[arg-type]
        try:
            ev.check_matches(inst)
        except InvalidInstanceError as exc:
            raise exc.with_file(exc.file or str(ev_path)) from None
        if ks[-1] > inst.num_scenarios:
            raise InvalidInstanceError(
                "--k", f"{ks[-1]} planning scenarios asked, the instance "
                f"has {inst.num_scenarios}", str(args.source))
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "scenario_count.csv"
    done = _read_done(csv_path)
    new: list[dict[str, Any]] = []
    total = len(ks) * len(planners)

    def say(line: str) -> None:
        if not args.quiet:
            print(line, flush=True)

    def on_row(row: dict[str, Any]) -> None:
        new.append(row)
        with atomic_write(csv_path, "w") as fh:
            fh.write(_csv_text(done + new))
        say(f"[{len(done) + len(new)}/{total}] K={row['k']} {row['label']}: "
            f"{row['status']}, {row['runtime']:.1f} s, in-sample "
            f"{_f(row['planning_mean'])}, realised mean "
            f"{_f(row['realised_mean'])}, CVaR {_f(row['realised_cvar'])}")

    kw: dict[str, Any] = {"time_limit": args.time_limit,
                          "threads": args.threads, "done": done,
                          "on_row": on_row}
    if is_instance:
        rows = scenario_count_rows(inst, ev, ks, planners, seed=args.seed,
                                   **kw)
    else:
        from ..engine.scenario import load_scenario

        targets = args.targets
        if targets is None:
            targets = load_scenario(args.source, case=args.case).targets.count
            if targets is None:
                raise InvalidInstanceError(
                    "--targets", "the scenario has no target count; give "
                    "--targets N")
        rows = scenario_count_study(
            args.source, args.case, targets, ks, planners, args.seed,
            linear=args.linear, evaluation_linear=False,
            workers=args.workers, progress=not args.quiet,
            cache=out / "instance", say=say, **kw)
    with atomic_write(csv_path, "w") as fh:
        fh.write(_csv_text(rows))
    md = ["| " + " | ".join(HEAD) + " |", "|" + "---|" * len(HEAD)]
    md += ["| " + " | ".join(r) + " |" for r in _table_rows(rows)]
    with atomic_write(out / "scenario_count.md", "w") as fh:
        fh.write("\n".join(md) + "\n")
    scenario_count_figure(rows, out / "scenario_count.png")
    print(table(_table_rows(rows), HEAD))
    print(f"wrote {', '.join(str(out / f) for f in FILES)}")
    return 0
