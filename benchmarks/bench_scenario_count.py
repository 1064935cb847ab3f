"""Realised reward against the number of planning scenarios K, on the
paper's days (the scenario-count study, issue 21).

For each target count: one instance with ``max(K)`` linearised planning
scenarios (models/paper.toml, ``sigma-1000m``, 24 h, seed 0; its own
evaluation column is a single linearised trajectory and is not used),
paired with the fully propagated evaluation set of the same day from
``tasking-opt generate`` (``--evaluation``: the collects are those of the
one nominal orbit, so the fingerprints match; the evaluation stream does
not depend on K). Without ``--evaluation`` the evaluation set is
propagated here (the mixed ensemble). Every planner runs on the first K
planning scenarios for each K and is scored on that one evaluation set.

    python benchmarks/bench_scenario_count.py --targets 1200 \\
        --evaluation /work/inst/paper-1200t-1000m.eval.npz \\
        --cache /tmp/sc --figures results/scenario-count \\
        -o benchmarks/results/scenario_count.json

The record is rewritten after every run; a rerun skips the runs already
in it (same day, K, label and settings). Figures, CSV and Markdown per day
go to ``--figures``.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from record import header, write

from tasking_opt.engine.generate import generate
from tasking_opt.engine.scenario import load_scenario
from tasking_opt.io import (
    atomic_write,
    read_evaluation,
    read_instance,
    write_together,
)
from tasking_opt.studies.scenario_count import (
    COLUMNS,
    Planner,
    scenario_count_figure,
    scenario_count_rows,
)

ROOT = Path(__file__).resolve().parents[1]
PLANNERS = [
    Planner("scenario MILP (backups)", "milp",
            {"objective": "scenario", "max_collects_per_target": 2}),
    Planner("CVaR MILP", "milp", {"objective": "cvar", "cvar_alpha": 0.1}),
]
#: ``--baseline``: one collect per target, the expected reward (with one
#: collect per target the sample average equals it)
BASELINE = Planner("expected MILP", "milp", {"objective": "expected"})


def instance_with_k(n: int, kmax: int, case: str, seed: int, cache: Path,
                    evaluation: Path | None) -> tuple[Any, Any, float]:
    """The day with ``kmax`` linearised planning scenarios and its
    evaluation set; generation wall time (0 when read from the cache)."""
    stem = cache / f"paper-{n}t-{case}-k{kmax}-s{seed}"
    sc = load_scenario(ROOT / "models" / "paper.toml", case=case, seed=seed,
                       planning_scenarios=kmax,
                       evaluation_scenarios=1 if evaluation else 100,
                       targets={"source": "wrs2", "count": n})
    t0, took = time.perf_counter(), 0.0
    try:
        inst = read_instance(f"{stem}.npz")
        ev = read_evaluation(f"{stem}.eval.npz")
    except (OSError, ValueError):
        inst, ev = generate(sc, linear=True, evaluation_linear=False,
                            progress=False)
        took = time.perf_counter() - t0
        cache.mkdir(parents=True, exist_ok=True)
        write_together([(inst, Path(f"{stem}.npz")),
                        (ev, Path(f"{stem}.eval.npz"))])
    if evaluation is not None:
        ev = read_evaluation(evaluation)
    ev.check_matches(inst)
    return inst, ev, took


def code_version() -> dict[str, Any]:
    """The commit the run imports, and whether the package differs from it
    (the solvers change while studies run)."""
    def git(*a: str) -> str:
        try:
            return subprocess.run(["git", *a], cwd=ROOT, capture_output=True,
                                  text=True, check=True).stdout.strip()
        except (OSError, subprocess.CalledProcessError):
            return ""
    return {"commit": git("rev-parse", "HEAD"),
            "package_modified": bool(git("status", "--porcelain",
                                         "tasking_opt"))}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--targets", type=int, default=1200)
    ap.add_argument("--k", type=int, nargs="+", default=[10, 30, 100, 300])
    ap.add_argument("--case", default="sigma-1000m")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--time-limit", type=float, default=120.0)
    ap.add_argument("--evaluation", type=Path)
    ap.add_argument("--cache", type=Path, default=Path("/tmp/scenario-count"))
    ap.add_argument("--figures", type=Path)
    ap.add_argument("--baseline", action="store_true",
                    help="also the expected-reward MILP")
    ap.add_argument("-o", "--output", type=Path, required=True)
    args = ap.parse_args(argv)
    planners = PLANNERS + ([BASELINE] if args.baseline else [])

    record: dict[str, Any] = {"days": {}}
    if args.output.is_file():
        record = json.loads(args.output.read_text())
    day_key = f"{args.targets}t-{args.case}"
    old = record.get("days", {}).get(day_key, {})
    record.update(header("bench_scenario_count.py: realised reward against "
                         "planning scenarios K"))
    kmax = max(args.k)
    inst, ev, took = instance_with_k(args.targets, kmax, args.case,
                                     args.seed, args.cache, args.evaluation)
    day = {
        "instance": inst.name, "collects": inst.num_collects,
        "planning_scenarios": inst.num_scenarios,
        "planning_ensemble": "linear",
        "evaluation": str(args.evaluation or "generated (nonlinear)"),
        "evaluation_scenarios": ev.num_scenarios,
        "time_limit_s": args.time_limit, "seed": args.seed,
        "code": code_version(),
        "generation_s": round(took, 1) if took else old.get("generation_s"),
        "rows": old.get("rows", []),
    }
    record["days"][day_key] = day

    def on_row(row: dict[str, Any]) -> None:
        day["rows"].append(row)
        write(args.output, record)
        print(f"K={row['k']:>4} {row['label']}: {row['status']}, "
              f"{row['runtime']:.1f} s, in-sample {row['planning_mean']:.1f}"
              f", realised mean {row['realised_mean']:.1f} sd "
              f"{row['realised_sd']:.1f} CVaR {row['realised_cvar']:.1f}",
              flush=True)

    rows = scenario_count_rows(inst, ev, args.k, planners,
                               time_limit=args.time_limit, seed=args.seed,
                               threads=1, done=list(day["rows"]),
                               on_row=on_row)
    day["rows"] = rows
    write(args.output, record)
    if args.figures:
        out = args.figures / day_key
        scenario_count_figure(rows, out / "scenario_count.png",
                              title=f"{inst.name}: realised reward on "
                              f"{ev.num_scenarios} evaluation scenarios "
                              "against K")
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=COLUMNS)
        w.writeheader()
        w.writerows(rows)
        with atomic_write(out / "scenario_count.csv", "w") as fh:
            fh.write(buf.getvalue())
    return 0


if __name__ == "__main__":
    sys.exit(main())
