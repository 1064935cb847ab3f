"""Solver comparison: every (instance, solver, settings) run, scored alike.

A grid of :class:`RunSpec` is executed on local processes (default) or on a
Dask cluster. Each finished run becomes one row -- runtime, nominal and
expected reward, realised reward over the held-out evaluation scenarios
(mean, sd, 5 % and 95 % quantiles), bound and gap -- appended to a CSV file
as soon as it finishes, so an interrupted comparison resumes where it
stopped: a rerun skips rows already in the file. Plans are saved beside the
table.
"""

from __future__ import annotations

import csv
import hashlib
import json
import logging
import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from ..evaluate import score
from ..exceptions import SolverError
from ..io import atomic_write, read_evaluation, read_instance, write

__all__ = [
    "COLUMNS",
    "RunSpec",
    "evaluation_path_for",
    "markdown_table",
    "parse_solver_spec",
    "read_rows",
    "run_grid",
    "run_one",
]

log = logging.getLogger("tasking_opt")

COLUMNS = [
    "key", "instance", "case", "solver", "label", "settings", "termination",
    "status", "objective_kind", "objective", "bound", "gap", "runtime",
    "collects", "nominal", "expected", "realised_mean", "realised_sd",
    "realised_q05", "realised_q95", "num_evaluation", "plan",
    "realised_cvar",
]


@dataclass(frozen=True)
class RunSpec:
    """One solver run on one instance.

    Parameters
    ----------
    instance
        Path of the instance file.
    evaluation
        Path of its evaluation set (None: realised columns stay empty).
    solver
        Registered solver name.
    options
        Options for :func:`tasking_opt.solvers.solve`.
    label
        Name of this solver setting in tables (default: the solver name).
    case
        Free text naming the instance's case in tables.
    """

    instance: str
    evaluation: str | None
    solver: str
    options: dict[str, Any] = field(default_factory=dict)
    label: str = ""
    case: str = ""

    @property
    def key(self) -> str:
        """Stable identity of the run, used to skip finished rows."""
        blob = json.dumps(
            [Path(self.instance).name, self.solver, self.options],
            sort_keys=True, default=str,
        )
        return hashlib.sha1(blob.encode()).hexdigest()[:16]

    @property
    def name(self) -> str:
        return self.label or self.solver


def parse_solver_spec(text: str) -> tuple[str, dict[str, str], str]:
    """Parse ``name[:key=value...][@label]`` into (name, options, label).

    Values stay strings; :func:`tasking_opt.solvers.make_params` converts
    and checks them, common options (``gap``, ``seed``...) included, as it
    does for ``-O key=value``. Dashes in keys become underscores.

    Examples
    --------
    >>> parse_solver_spec("milp:formulation=strong:objective=scenario@milp-s")
    ('milp', {'formulation': 'strong', 'objective': 'scenario'}, 'milp-s')
    """
    text, _, label = text.partition("@")
    name, *parts = text.split(":")
    opts: dict[str, str] = {}
    for part in parts:
        key, sep, value = part.partition("=")
        if not sep or not key:
            raise SolverError(
                f"solver spec {text!r}: {part!r} must look like key=value"
            )
        opts[key.replace("-", "_")] = value
    if not name:
        raise SolverError(f"solver spec {text!r} has no solver name")
    return name, opts, label or ""


def evaluation_path_for(instance: str | Path) -> Path | None:
    """``X.eval.npz`` beside instance ``X.npz``, if it exists."""
    p = Path(instance)
    cand = p.with_name(p.name.removesuffix(".npz") + ".eval.npz")
    return cand if cand.is_file() else None


def _fmt(x: Any) -> Any:
    return "" if x is None else x


def run_one(spec: RunSpec, plan_dir: str | None = None) -> dict[str, Any]:
    """Run one spec and return its table row (runs in a worker process)."""
    from ..solvers import solve

    inst = read_instance(spec.instance)
    ev = read_evaluation(spec.evaluation) if spec.evaluation else None
    res = solve(inst, solver=spec.solver, **spec.options)
    s = score(res.plan, inst, ev)
    plan_path = ""
    if plan_dir:
        stem = Path(spec.instance).name.removesuffix(".npz")
        plan_path = str(Path(plan_dir) / f"{stem}.{spec.name}.plan.json")
        write(res.plan, plan_path)
    return {
        "key": spec.key,
        "instance": Path(spec.instance).name.removesuffix(".npz"),
        "case": spec.case,
        "solver": spec.solver,
        "label": spec.name,
        "settings": json.dumps(spec.options, sort_keys=True, default=str),
        "termination": res.termination.value,
        "status": res.status.value,
        "objective_kind": res.objective_kind,
        "objective": res.objective,
        "bound": _fmt(res.bound),
        "gap": _fmt(res.gap),
        "runtime": round(res.runtime, 4),
        "collects": len(res.plan),
        "nominal": s.nominal,
        "expected": s.expected,
        "realised_mean": _fmt(s.realised_mean),
        "realised_sd": _fmt(s.realised_sd),
        "realised_q05": _fmt(s.realised_q05),
        "realised_q95": _fmt(s.realised_q95),
        "num_evaluation": s.num_evaluation,
        "plan": plan_path,
        "realised_cvar": _fmt(s.realised_cvar),
    }


def read_rows(path: str | Path) -> list[dict[str, str]]:
    """Rows of a results CSV; a torn last line (a crash) is ignored."""
    path = Path(path)
    if not path.is_file():
        return []
    with path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    return [r for r in rows if r.get("plan") is not None and r.get("key")]


def _upgrade(path: Path) -> None:
    """Rewrite a results table written with fewer columns (an older
    version) under today's header, the new cells empty, so that appended
    rows line up."""
    with path.open(newline="") as fh:
        head = next(csv.reader(fh), None)
    if head is None or head == COLUMNS:
        return
    rows = read_rows(path)
    with atomic_write(path, "w") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS, restval="")
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in COLUMNS})


def _append(path: Path, row: dict[str, Any]) -> None:
    if path.is_file() and path.stat().st_size:
        _upgrade(path)
    new = not path.is_file() or path.stat().st_size == 0
    with path.open("a", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        if new:
            w.writeheader()
        w.writerow(row)
        fh.flush()
        os.fsync(fh.fileno())


def run_grid(
    specs: Sequence[RunSpec],
    out_csv: str | Path,
    *,
    plan_dir: str | Path | None = None,
    workers: int = 1,
    scheduler: str | None = None,
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
) -> list[dict[str, str]]:
    """Run every spec not yet in ``out_csv``, appending rows as they finish.

    Parameters
    ----------
    specs
        The grid.
    out_csv
        Results table (created, or resumed).
    plan_dir
        Folder for the plans (created).
    workers
        Local worker processes (1: run in this process).
    scheduler
        Address of a Dask scheduler; overrides ``workers``.
    progress
        Called as ``progress(done, total, row)`` after each run.

    Returns
    -------
    list of dict
        All rows of ``out_csv`` after the run.
    """
    out_csv = Path(out_csv)
    out_csv.parent.mkdir(parents=True, exist_ok=True)
    if plan_dir is not None:
        Path(plan_dir).mkdir(parents=True, exist_ok=True)
    done = {r["key"] for r in read_rows(out_csv)}
    todo = [s for s in specs if s.key not in done]
    total = len(todo)
    pdir = None if plan_dir is None else str(plan_dir)

    def finish(i: int, row: dict[str, Any]) -> None:
        _append(out_csv, row)
        if progress:
            progress(i, total, row)

    if scheduler:
        from dask.distributed import Client, as_completed

        with Client(scheduler) as client:
            futs = [client.submit(run_one, s, pdir, pure=False) for s in todo]
            for i, fut in enumerate(as_completed(futs), 1):
                finish(i, fut.result())
    elif workers <= 1 or total <= 1:
        for i, s in enumerate(todo, 1):
            finish(i, run_one(s, pdir))
    else:
        ctx = get_context("spawn")
        with ProcessPoolExecutor(workers, mp_context=ctx) as pool:
            pending = {pool.submit(run_one, s, pdir) for s in todo}
            i = 0
            while pending:
                fin, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in fin:
                    i += 1
                    finish(i, fut.result())
    return read_rows(out_csv)


def _num(x: Any, digits: int = 1) -> str:
    if x in (None, ""):
        return "-"
    try:
        return f"{float(x):,.{digits}f}"
    except ValueError:
        return str(x)


def markdown_table(rows: Iterable[dict[str, Any]]) -> str:
    """The comparison as a Markdown table, one line per row."""
    head = ["instance", "case", "solver", "status", "runtime (s)", "nominal",
            "expected", "mean", "sd", "q05", "q95", "bound", "gap (%)"]
    out = ["| " + " | ".join(head) + " |",
           "|" + "|".join("---" for _ in head) + "|"]
    for r in rows:
        gap = r.get("gap")
        out.append("| " + " | ".join([
            str(r["instance"]), str(r.get("case") or "-"), str(r["label"]),
            str(r["status"]), _num(r["runtime"], 2), _num(r["nominal"]),
            _num(r["expected"]), _num(r["realised_mean"]),
            _num(r["realised_sd"]), _num(r["realised_q05"]),
            _num(r["realised_q95"]), _num(r["bound"]),
            "-" if gap in (None, "") else f"{100 * float(gap):.2f}",
        ]) + " |")
    return "\n".join(out)
