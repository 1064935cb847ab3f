"""CLI solve: inputs are checked before the solve starts."""

from __future__ import annotations

from pathlib import Path

import pytest

from tasking_opt import io
from tasking_opt.cli import main
from tasking_opt.plan import Plan

from ..helpers import DATA


class SolveStarted(Exception):
    pass


@pytest.fixture
def no_solve(monkeypatch):
    """The solver raises: a refusal must come before it."""
    import tasking_opt.cli.solve as solve

    def work(*args, **kwargs):
        raise SolveStarted

    monkeypatch.setattr(solve, "solve", work)


def one_error(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    return err[0]


def test_solve_writes_the_plan(tmp_path: Path, capsys):
    out = tmp_path / "p.json"
    assert main(["solve", str(DATA / "random8.npz"), "-s", "greedy",
                 "-e", str(DATA / "random8.eval.npz"), "-o", str(out)]) == 0
    plan = io.read_plan(out)
    assert len(plan) > 0
    assert "realised reward on 100 evaluation scenarios" in \
        capsys.readouterr().out


def test_solve_refuses_an_evaluation_set_of_another_instance_before_solving(
        tmp_path: Path, capsys, no_solve):
    out = tmp_path / "p.json"
    code = main(["solve", str(DATA / "chain3.npz"), "-s", "greedy", "-e",
                 str(DATA / "random8.eval.npz"), "-o", str(out)])
    assert code == 1
    line = one_error(capsys)
    assert line.startswith(f"error: {DATA / 'random8.eval.npz'}: ")
    assert "belongs to another instance" in line
    assert not out.exists()


@pytest.mark.parametrize("plan, problem", [
    (Plan([0], instance_fingerprint="a" * 64),
     "instance_fingerprint: plan was made for another instance"),
    (Plan([0, 239]), "collects: collect 239 is not one of the instance's "
     "239 collects"),
    (Plan([-1]), "collect -1 is not one of"),
])
def test_solve_refuses_a_warm_start_made_for_another_instance(
        plan: Plan, problem: str, tmp_path: Path, capsys, no_solve):
    warm = io.write(plan, tmp_path / "warm.json")
    out = tmp_path / "p.json"
    code = main(["solve", str(DATA / "random8.npz"), "-s", "greedy",
                 "--warm-start", str(warm), "-o", str(out)])
    assert code == 1
    line = one_error(capsys)
    assert line.startswith(f"error: {warm}: ") and problem in line
    assert not out.exists()


def test_solve_accepts_a_warm_start_of_its_instance(tmp_path: Path,
                                                    monkeypatch):
    """The control: the plan's own fingerprint and valid indices pass, and
    the plan reaches the solver."""
    import tasking_opt.cli.solve as solve

    inst = io.read_instance(DATA / "random8.npz")
    seen = {}

    def work(instance, solver, **kw):
        seen.update(kw)
        raise SystemExit(0)

    monkeypatch.setattr(solve, "solve", work)
    warm = io.write(Plan([0, inst.num_collects - 1],
                         instance_fingerprint=inst.fingerprint),
                    tmp_path / "warm.json")
    with pytest.raises(SystemExit):
        main(["solve", str(DATA / "random8.npz"), "-s", "greedy",
              "--warm-start", str(warm), "-o", str(tmp_path / "p.json")])
    assert seen["initial_plan"].collects.tolist() == [0, inst.num_collects - 1]


def test_solve_takes_quiet_like_the_other_commands(tmp_path: Path, capsys):
    loud, quiet = tmp_path / "loud.json", tmp_path / "quiet.json"
    args = ["solve", str(DATA / "random8.npz"), "-s", "greedy",
            "--time-limit", "5"]
    assert main([*args, "-o", str(loud)]) == 0
    assert main([*args, "-q", "-o", str(quiet)]) == 0
    assert quiet.read_bytes() == loud.read_bytes()
    assert capsys.readouterr().err == ""
