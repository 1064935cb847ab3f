"""``tasking-opt compare``: table output, files, errors."""

from __future__ import annotations

from pathlib import Path

from tasking_opt.cli import main

from ..helpers import DATA


def test_compare_writes_tables(tmp_path: Path, capsys):
    code = main(["compare", str(DATA / "random8.npz"), "--solvers",
                 "greedy,greedy:rule=probability@greedy-p", "-o",
                 str(tmp_path), "--workers", "1"])
    assert code == 0
    out = capsys.readouterr().out
    assert "[2/2]" in out and "greedy-p" in out
    assert (tmp_path / "results.csv").is_file()
    assert "| random8 |" in (tmp_path / "results.md").read_text()
    assert len(list((tmp_path / "plans").glob("*.plan.json"))) == 2


def test_compare_unknown_solver(tmp_path: Path, capsys):
    code = main(["compare", str(DATA / "random8.npz"), "--solvers", "nope",
                 "-o", str(tmp_path)])
    assert code == 1
    assert "unknown solver 'nope'" in capsys.readouterr().err
    assert not (tmp_path / "results.csv").exists()


def test_two_settings_of_one_solver_keep_apart_rows_and_plans(
        tmp_path: Path, capsys):
    code = main(["compare", str(DATA / "random8.npz"), "--solvers",
                 "greedy:rule=earliest,greedy:rule=probability", "-o",
                 str(tmp_path), "--workers", "1"])
    assert code == 0
    out = capsys.readouterr().out
    assert "greedy:rule=earliest" in out and "greedy:rule=probability" in out
    assert len(list((tmp_path / "plans").glob("*.plan.json"))) == 2


def test_two_runs_of_one_label_are_refused(tmp_path: Path, capsys):
    code = main(["compare", str(DATA / "random8.npz"), "--solvers",
                 "greedy@g,greedy:rule=probability@g", "-o", str(tmp_path)])
    assert code == 1
    assert "names 'g' twice" in capsys.readouterr().err
    assert not (tmp_path / "results.csv").exists()
