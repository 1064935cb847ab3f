"""CLI validate: good files pass, each bad file fails with one line."""

from __future__ import annotations

import pytest

from tasking_opt.cli import main

from ..helpers import DATA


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


def test_validate_checks_a_plan_against_its_instance(tmp_path, capsys):
    from tasking_opt import io
    from tasking_opt.plan import Plan

    io.write(Plan([0, 0]), tmp_path / "twice.json")
    io.write(Plan([0]), tmp_path / "ok.json")
    code = main(["validate", "--instance", str(DATA / "random8.npz"),
                 str(tmp_path / "twice.json"), str(tmp_path / "ok.json"),
                 str(DATA / "random8.eval.npz"), str(DATA / "chain3.plan.json")])
    captured = capsys.readouterr()
    assert code == 1
    err = captured.err.strip().splitlines()
    assert err[0] == (f"error: {tmp_path / 'twice.json'}: plan: infeasible "
                      "on the instance: collect 0 taken twice")
    assert len(err) == 2 and "chain3.plan.json" in err[1]
    assert captured.out.splitlines() == [
        f"ok: {tmp_path / 'ok.json'}", f"ok: {DATA / 'random8.eval.npz'}"]


def test_validate_refuses_an_evaluation_set_of_another_instance(capsys):
    assert main(["validate", "-i", str(DATA / "chain3.npz"),
                 str(DATA / "random8.eval.npz")]) == 1
    assert "belongs to another instance" in capsys.readouterr().err


def test_validate_without_instance_says_only_the_format_was_checked(capsys):
    assert main(["validate", str(DATA / "chain3.plan.json")]) == 0
    out = capsys.readouterr().out
    assert "format only" in out and "--instance" in out
