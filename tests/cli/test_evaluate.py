"""CLI evaluate: the scorer's figures in a table; infeasible plans and
mismatched evaluation sets exit 1."""

from __future__ import annotations

from pathlib import Path

import pytest

from tasking_opt import io
from tasking_opt.cli import main
from tasking_opt.evaluate import score
from tasking_opt.instance import EvaluationSet
from tasking_opt.plan import Plan

from ..helpers import DATA


def test_evaluate(tmp_path: Path, capsys):
    """The table row carries the shared scorer's figures for the plan."""
    inst = io.read_instance(DATA / "random8.npz")
    ev = io.read_evaluation(DATA / "random8.eval.npz")
    io.write(Plan([0], solver="hand"), tmp_path / "p.json")
    assert main(["evaluate", str(DATA / "random8.npz"),
                 str(DATA / "random8.eval.npz"), str(tmp_path / "p.json")]) == 0
    lines = capsys.readouterr().out.splitlines()
    s = score(Plan([0]), inst, ev)
    row = next(ln.split() for ln in lines if ln.startswith("p.json"))
    assert row[:4] == ["p.json", "hand", "yes", "1"]
    assert [float(x) for x in row[4:]] == pytest.approx(
        [s.nominal, s.expected, s.realised_mean, s.realised_sd,
         s.realised_q05, s.realised_q95, s.realised_cvar], abs=0.005)
    assert f"({s.num_evaluation} evaluation scenarios)" in lines


def test_evaluate_infeasible_plan_says_why_and_prints_no_rewards(
        tmp_path: Path, capsys):
    io.write(Plan([0, 0]), tmp_path / "bad.json")
    io.write(Plan([0]), tmp_path / "good.json")
    assert main(["evaluate", str(DATA / "random8.npz"),
                 str(DATA / "random8.eval.npz"), str(tmp_path / "bad.json"),
                 str(tmp_path / "good.json")]) == 1
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    assert err == [f"error: {tmp_path / 'bad.json'}: plan: infeasible on "
                   "the instance, not scored: collect 0 taken twice"]
    rows = {r[0]: r for r in map(str.split, captured.out.splitlines())
            if r and r[0].endswith(".json")}
    assert rows["bad.json"][2:] == ["no", "2"] + ["-"] * 7
    assert rows["good.json"][2] == "yes" and "-" not in rows["good.json"][3:]


def test_evaluate_mismatched_eval(tmp_path: Path, capsys):
    io.write(Plan([0]), tmp_path / "p.json")
    code = main(["evaluate", str(DATA / "chain3.npz"),
                 str(DATA / "random8.eval.npz"), str(tmp_path / "p.json")])
    assert code == 1
    assert "another instance" in capsys.readouterr().err


def test_evaluate_backups_cvar_and_threshold(tmp_path: Path, capsys):
    """A plan with a backup is scored with a target once per scenario; the
    CVaR level and the threshold column follow the options."""
    inst = io.read_instance(DATA / "one_target_two_windows.npz")
    plan = Plan([0, 3], solver="hand", max_collects_per_target=2)
    io.write(plan, tmp_path / "b.json")
    # the plan file says what it allows, and reads back the same
    assert io.read_plan(tmp_path / "b.json") == plan
    ev = EvaluationSet(inst.fingerprint, inst.feasible, inst.meta)
    io.write(ev, tmp_path / "e.npz")
    assert main(["evaluate", str(DATA / "one_target_two_windows.npz"),
                 str(tmp_path / "e.npz"), str(tmp_path / "b.json"),
                 "--alpha", "0.5", "--threshold", "1"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "cvar50" in out[0] and "P(>=1)" in out[0]
    row = next(ln.split() for ln in out if ln.startswith("b.json"))
    s = score(plan, inst, ev, alpha=0.5, threshold=1.0)
    assert [float(x) for x in row[-2:]] == pytest.approx(
        [s.realised_cvar, s.threshold_probability], abs=0.005)
    assert s.threshold_probability == 1.0


@pytest.mark.parametrize("alpha", ["0", "1.5", "nan"])
def test_evaluate_bad_alpha(alpha, tmp_path: Path, capsys):
    io.write(Plan([0]), tmp_path / "p.json")
    assert main(["evaluate", str(DATA / "random8.npz"),
                 str(DATA / "random8.eval.npz"), str(tmp_path / "p.json"),
                 "--alpha", alpha]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "alpha must be in (0, 1]" in err[0]
