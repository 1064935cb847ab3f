"""CLI: info, validate, evaluate; errors are one line, no traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tasking_opt import io
from tasking_opt.cli import main
from tasking_opt.plan import Plan

from ..helpers import DATA


def test_info_instance(capsys):
    assert main(["info", str(DATA / "random8.npz")]) == 0
    out = capsys.readouterr().out
    assert "collects" in out and "p(collect) mean" in out


def test_info_eval_and_plan(capsys):
    assert main(["info", str(DATA / "random8.eval.npz"),
                 str(DATA / "chain3.plan.json")]) == 0
    out = capsys.readouterr().out
    assert "evaluation scenarios (M)" in out and "plan" in out


def test_validate_good_and_bad(capsys):
    assert main(["validate", str(DATA / "chain3.npz")]) == 0
    code = main(["validate", str(DATA / "chain3.npz"),
                 str(DATA / "bad" / "nan_in_collect_start.npz")])
    captured = capsys.readouterr()
    assert code == 1
    assert "ok:" in captured.out
    assert "collects.start: contains NaN" in captured.err


@pytest.mark.parametrize("bad", sorted(p.name for p in (DATA / "bad").iterdir()))
def test_validate_rejects_each_bad_file(bad, capsys):
    assert main(["validate", str(DATA / "bad" / bad)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")


def test_evaluate(tmp_path: Path, capsys):
    inst = io.read_instance(DATA / "random8.npz")
    io.write(Plan([0], solver="hand"), tmp_path / "p.json")
    assert main(["evaluate", str(DATA / "random8.npz"),
                 str(DATA / "random8.eval.npz"), str(tmp_path / "p.json")]) == 0
    out = capsys.readouterr().out
    assert "mean" in out and "hand" in out and inst.num_collects


def test_evaluate_infeasible_plan_exits_1(tmp_path: Path, capsys):
    io.write(Plan([0, 0]), tmp_path / "p.json")
    assert main(["evaluate", str(DATA / "random8.npz"),
                 str(DATA / "random8.eval.npz"), str(tmp_path / "p.json")]) == 1
    assert "taken twice" in capsys.readouterr().out


def test_evaluate_mismatched_eval(tmp_path: Path, capsys):
    io.write(Plan([0]), tmp_path / "p.json")
    code = main(["evaluate", str(DATA / "chain3.npz"),
                 str(DATA / "random8.eval.npz"), str(tmp_path / "p.json")])
    assert code == 1
    assert "another instance" in capsys.readouterr().err


def test_console_error_has_no_traceback():
    proc = subprocess.run(
        [sys.executable, "-m", "tasking_opt", "info",
         str(DATA / "bad" / "not_a_zip.npz")],
        capture_output=True, text=True, check=False,
    )
    assert proc.returncode == 1
    assert proc.stderr.startswith("error: ")
    assert "Traceback" not in proc.stderr
