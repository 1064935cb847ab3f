"""How far past its time limit each solver returns (issue 19: a limit is a
promise: within max(5 %, 2 s) of it on an idle machine).

Runs every registered solver (defaults, one thread, seed 0) with each time
limit on synthetic days of several sizes and on any engine-made instance
given with ``--instance``, and prints the wall time of each ``solve()``
call minus its limit, then the worst and the median overrun per solver.
Each solver first solves a tiny day once, so that imports and the loading
of compiled code (about 1-2 s in a fresh process) are not counted.

With ``--robust`` it also runs the robust objectives (issue 26): milp,
cpsat, milp-fixing and milp-cvxpy with ``objective=cvar`` and
``objective=scenario``, greedy ``rule=scenario``, mdp and mcts, each with
``max_collects_per_target=2``; ``--cases`` adds any ``solver:key=value``
spec. An existing output file's records are kept under ``earlier``;
with ``--merge`` only its rows of the same day, case and limit are
replaced (the run that measured each replaced row is under ``merges``).

Usage::

    python benchmarks/bench_overrun.py                       # 60/400/1200, 1 5 30 s
    python benchmarks/bench_overrun.py --limits 1 5 --targets 60 400 \\
        --instance /tmp/e1200g.npz -o benchmarks/results/bench_overrun.json
    python benchmarks/bench_overrun.py --targets --limits 2 5 10 --robust \\
        --instance /tmp/day1200.npz /tmp/day600.npz -o ...
    python benchmarks/bench_overrun.py --targets --limits 2 5 10 \\
        --solvers mdp mcts --cases mdp:max_collects_per_target=2 \\
        mcts:max_collects_per_target=2 --instance ... --merge -o ...

Timings are wall-clock on whatever machine runs it: say what else ran.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any

from record import header, write

from tasking_opt.engine.synthetic import chain_instance, random_instance
from tasking_opt.solvers import get_solver, solve, solver_names

#: The robust objectives of issue 26's table, as ``solver:key=value``.
ROBUST = [
    *(f"{s}:objective={o}:max_collects_per_target=2"
      for s in ("milp", "cpsat", "milp-fixing", "milp-cvxpy")
      for o in ("cvar", "scenario")),
    "greedy:rule=scenario:max_collects_per_target=2",
    "mdp:max_collects_per_target=2",
    "mcts:max_collects_per_target=2",
]

#: synthetic day per size: the 60-target day is the dense 30-minute one
#: where solvers returned less than greedy; the others are whole days
HORIZON = {60: 1800.0}


def days(targets: list[int], paths: list[str]) -> list[tuple[str, Any]]:
    """(label, instance) of every day to run on."""
    out = []
    for nt in targets:
        h = HORIZON.get(nt, 86400.0)
        inst, _ = random_instance(nt, horizon=h, seed=0, reward="random")
        out.append((f"random_instance({nt}, horizon={h:.0f}, seed=0, "
                    f"reward='random')", inst))
    for p in paths:
        from tasking_opt.io import read_instance

        out.append((p, read_instance(p)))
    return out


def parse_case(spec: str) -> tuple[str, dict[str, Any]]:
    """``"milp:objective=cvar:max_collects_per_target=2"`` -> the solver
    and its options (integers as int)."""
    name, *pairs = spec.split(":")
    opts: dict[str, Any] = {}
    for kv in pairs:
        key, value = kv.split("=", 1)
        opts[key] = int(value) if value.isdigit() else value
    return name, opts


def label(solver: str, opts: dict[str, Any]) -> str:
    """The case's name in the summary: the solver, then its options."""
    return " ".join([solver, *(f"{k}={v}" for k, v in opts.items())])


def run(inst: Any, solver: str, limit: float,
        opts: dict[str, Any] | None = None) -> dict[str, Any]:
    """One timed solve; the row of the table (``options`` only where the
    case sets some)."""
    opts = opts or {}
    extra = {"options": opts} if opts else {}
    t0 = time.perf_counter()
    try:
        res = solve(inst, solver=solver, time_limit=limit, threads=1, seed=0,
                    **opts)
    except Exception as exc:  # report and go on
        return {"solver": solver, **extra, "limit_s": limit,
                "error": f"{type(exc).__name__}: {exc}"}
    wall = time.perf_counter() - t0
    return {"solver": solver, **extra, "limit_s": limit,
            "wall_s": round(wall, 2),
            "overrun_s": round(wall - limit, 2),
            "termination": res.termination.value,
            "objective": round(res.objective, 4),
            "objective_kind": res.objective_kind, "collects": len(res.plan)}


def summary(rows: list[dict[str, Any]]) -> dict[str, dict[str, float]]:
    """Worst and median overrun per solver, and the worst share of the
    allowance max(5 % of the limit, 2 s)."""
    out = {}
    names = {label(r["solver"], r.get("options", {})) for r in rows}
    for s in sorted(names):
        mine = [r for r in rows if "overrun_s" in r
                and label(r["solver"], r.get("options", {})) == s]
        if not mine:
            continue
        over = [r["overrun_s"] for r in mine]
        allow = [r["overrun_s"] / max(0.05 * r["limit_s"], 2.0) for r in mine]
        out[s] = {"worst_s": max(over), "median_s": statistics.median(over),
                  "worst_of_allowance": round(max(allow), 2),
                  "runs": len(mine)}
    return out


def earlier(path: Path) -> list[dict[str, Any]]:
    """The records already in ``path`` (none if it does not exist)."""
    if not path.exists():
        return []
    old = json.loads(path.read_text())
    return [{k: v for k, v in old.items() if k != "earlier"},
            *old.get("earlier", [])]


def row_key(row: dict[str, Any]) -> tuple[Any, ...]:
    """What a row measures: the day, the case and the limit."""
    return (row["case"], label(row["solver"], row.get("options", {})),
            row["limit_s"])


def merged(path: Path, rows: list[dict[str, Any]],
           run: dict[str, Any]) -> dict[str, Any]:
    """The record in ``path`` with ``rows`` in place of the rows that
    measure the same (day, case, limit) and beside the others; each new
    row names its run in ``merges`` (command, date, machine load, notes),
    and the summary is recomputed over all the rows."""
    old = json.loads(path.read_text())
    merges = [*old.get("merges", []), run]
    new = {row_key(r): {**r, "merge": len(merges) - 1} for r in rows}
    kept = [r for r in old["rows"] if row_key(r) not in new]
    all_rows = kept + list(new.values())
    return {**old, "summary": summary(all_rows), "rows": all_rows,
            "merges": merges}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--targets", type=int, nargs="*", default=[60, 400, 1200])
    ap.add_argument("--instance", nargs="*", default=[],
                    help="engine-made instance .npz files")
    ap.add_argument("--limits", type=float, nargs="+", default=[1, 5, 30])
    ap.add_argument("--solvers", nargs="+", default=None,
                    help="default: every registered, available solver")
    ap.add_argument("--robust", action="store_true",
                    help="also the robust objectives of issue 26")
    ap.add_argument("--cases", nargs="*", default=[],
                    help="more cases as solver:key=value:key=value")
    ap.add_argument("--note", default="",
                    help="what else ran on the machine (recorded)")
    ap.add_argument("-o", "--output", type=Path, default=None,
                    help="write the JSON record here")
    ap.add_argument("--merge", action="store_true",
                    help="replace only the rows of the same day, case and "
                    "limit in the output's record, keep the others")
    args = ap.parse_args(argv)
    solvers = args.solvers if args.solvers is not None else [
        s for s in solver_names() if get_solver(s)().available()]
    cases = [(s, {}) for s in solvers] + [
        parse_case(c) for c in (ROBUST if args.robust else []) + args.cases]
    for s, opts in cases:  # imports and compiled code loaded before timing
        solve(chain_instance(3), solver=s, time_limit=10.0, threads=1,
              **opts)
    rows = []
    for name, inst in days(args.targets, args.instance):
        print(f"\n{name}: {inst.num_collects:,} collects", flush=True)
        for limit in args.limits:
            for s, opts in cases:
                row = {"case": name, "collects": inst.num_collects,
                       **run(inst, s, limit, opts)}
                rows.append(row)
                print(f"  {label(s, opts):<56} limit {limit:>5.0f} s  " + (
                    row["error"] if "error" in row else
                    f"wall {row['wall_s']:>7.2f} s  overrun "
                    f"{row['overrun_s']:>+6.2f} s  {row['termination']}"),
                    flush=True)
    table = summary(rows)
    print(f"\n{'solver':<56} {'worst s':>8} {'median s':>9} "
          f"{'worst/allowance':>16}")
    for s, v in table.items():
        print(f"{s:<56} {v['worst_s']:>+8.2f} {v['median_s']:>+9.2f} "
              f"{v['worst_of_allowance']:>16.2f}")
    if args.output is not None and args.merge and args.output.exists():
        this = {k: v for k, v in header("").items() if k != "benchmark"}
        write(args.output, merged(args.output, rows, {
            **this, "notes": [args.note] if args.note else []}))
    elif args.output is not None:
        record = {
            **header("bench_overrun.py: wall time of solve() minus the "
                     "time limit, every solver, defaults, one thread, "
                     "seed 0"),
            "notes": ["each solver solved a 3-collect day first (imports "
                      "and compiled code not counted)",
                      "allowance = max(5 % of the limit, 2 s)",
                      *([args.note] if args.note else [])],
            "summary": table, "rows": rows,
        }
        write(args.output, {**record, "earlier": earlier(args.output)})
    return 0 if all(math.isfinite(r.get("wall_s", 0)) for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
