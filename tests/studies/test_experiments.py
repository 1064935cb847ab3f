"""Solver comparison: rows, resume, Markdown, solver specs."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from tasking_opt.exceptions import SolverError
from tasking_opt.studies.experiments import (
    RunSpec,
    markdown_table,
    parse_solver_spec,
    read_rows,
    run_grid,
)

from ..helpers import DATA


def _specs():
    inst = str(DATA / "random8.npz")
    ev = str(DATA / "random8.eval.npz")
    return [
        RunSpec(inst, ev, "greedy"),
        RunSpec(inst, ev, "greedy", {"rule": "probability"}, "greedy-p"),
    ]


def test_grid_rows_and_resume(tmp_path: Path):
    out = tmp_path / "r.csv"
    seen = []
    rows = run_grid(_specs(), out, plan_dir=tmp_path / "plans",
                    progress=lambda i, n, r: seen.append((i, n)))
    assert seen == [(1, 2), (2, 2)]
    assert [r["label"] for r in rows] == ["greedy", "greedy-p"]
    for r in rows:
        assert float(r["realised_mean"]) <= float(r["nominal"])
        assert Path(r["plan"]).is_file()
        assert int(r["num_evaluation"]) == 100
    # a rerun skips both rows
    seen.clear()
    again = run_grid(_specs(), out, plan_dir=tmp_path / "plans",
                     progress=lambda i, n, r: seen.append((i, n)))
    assert seen == [] and len(again) == 2


def test_torn_last_line_is_ignored(tmp_path: Path):
    out = tmp_path / "r.csv"
    run_grid(_specs()[:1], out)
    with out.open("a") as fh:
        fh.write("deadbeef,random8,,greedy")  # a crash mid-row
    rows = read_rows(out)
    assert len(rows) == 1
    with out.open() as fh:
        assert len(list(csv.reader(fh))) == 3


def test_markdown(tmp_path: Path):
    rows = run_grid(_specs(), tmp_path / "r.csv")
    md = markdown_table(rows)
    assert md.count("\n") == 3 and "greedy-p" in md


def test_solver_spec():
    assert parse_solver_spec("graph") == ("graph", {}, "")
    assert parse_solver_spec("mdp:depth=3@mdp3") == ("mdp", {"depth": "3"},
                                                     "mdp3")
    with pytest.raises(SolverError, match="key=value"):
        parse_solver_spec("mdp:depth")


def test_common_options_in_a_compare_spec_are_converted(tmp_path: Path):
    # "gap must be in [0, 1), got '0.01'" before: spec values are strings
    name, opts, label = parse_solver_spec(
        "greedy:gap=0.01:seed=3:threads=1:time-limit=5:verbose=false@g")
    spec = RunSpec(str(DATA / "random8.npz"), None, name, opts, label)
    rows = run_grid([spec], tmp_path / "r.csv", plan_dir=tmp_path / "plans")
    assert [r["label"] for r in rows] == ["g"]
    plan = json.loads(Path(rows[0]["plan"]).read_text())
    assert (plan["settings"]["gap"], plan["settings"]["seed"],
            plan["settings"]["threads"], plan["settings"]["time_limit"]) \
        == (0.01, 3, 1, 5.0)


def test_compare_accepts_gap_and_seed_in_a_spec(tmp_path: Path, capsys):
    from tasking_opt.cli import main

    code = main(["compare", str(DATA / "random8.npz"), "--solvers",
                 "greedy:gap=0.01:seed=3:threads=1", "-o", str(tmp_path),
                 "--workers", "1"])
    assert code == 0, capsys.readouterr().err
    assert len(read_rows(tmp_path / "results.csv")) == 1


def test_bad_common_option_in_a_compare_spec_fails_before_any_run(
        tmp_path: Path, capsys):
    from tasking_opt.cli import main

    code = main(["compare", str(DATA / "random8.npz"), "--solvers",
                 "greedy,greedy:gap=2", "-o", str(tmp_path),
                 "--workers", "1"])
    assert code == 1
    assert capsys.readouterr().err == (
        "error: option 'gap' of solver 'greedy' must be in [0, 1); "
        "got '2'\n")
    assert not (tmp_path / "results.csv").exists()


def test_a_table_of_an_older_version_gains_the_new_columns(tmp_path: Path):
    out = tmp_path / "r.csv"
    run_grid(_specs()[:1], out)
    with out.open(newline="") as fh:
        rows = list(csv.reader(fh))
    # the table as a version without the CVaR column wrote it
    cut = rows[0].index("realised_cvar")
    with out.open("w", newline="") as fh:
        csv.writer(fh).writerows([r[:cut] + r[cut + 1:] for r in rows])
    got = run_grid(_specs(), out)
    assert [r["label"] for r in got] == ["greedy", "greedy-p"]
    assert got[0]["realised_cvar"] == "" and float(got[1]["realised_cvar"])
    assert float(got[0]["realised_mean"]) == float(rows[1][
        rows[0].index("realised_mean")])
