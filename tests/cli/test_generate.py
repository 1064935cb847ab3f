"""CLI generate: both files written, one-line errors and no output on bad
input, target files."""

from __future__ import annotations

from pathlib import Path

import pytest

from tasking_opt.cli import main
from tasking_opt.io import read_evaluation, read_instance

from ..helpers import DATA as TEST_DATA

DATA = TEST_DATA / "scenarios"
ROOT = Path(__file__).resolve().parents[2]


def test_cli_generate_writes_both_files(tmp_path, capsys):
    scen = tmp_path / "s.toml"
    scen.write_text(
        (DATA / "Ok.toml").read_text().replace(
            'horizon = 3600.0', 'horizon = 1800.0\nplanning_scenarios = 2\n'
            'evaluation_scenarios = 2'))
    out = tmp_path / "out" / "x"
    rc = main(["generate", str(scen), "--targets", "50", "--seed", "3",
               "--workers", "1", "-q", "-o", str(out)])
    assert rc == 0
    inst = read_instance(tmp_path / "out" / "x.npz")
    ev = read_evaluation(tmp_path / "out" / "x.eval.npz")
    ev.check_matches(inst)
    assert inst.num_targets == 50 and inst.meta.seed == 3
    assert "wrote" in capsys.readouterr().out


@pytest.mark.parametrize("defect", ["NegativeSigma", "NotToml",
                                    "UnknownTopKey"])
def test_cli_bad_scenario_one_error_no_file(defect, tmp_path, capsys):
    out = tmp_path / "out" / "x"
    rc = main(["generate", str(DATA / f"{defect}.toml"), "-o", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 1 and len(err) == 1 and err[0].startswith("error: ")
    assert str(DATA / f"{defect}.toml") in err[0]
    assert not (tmp_path / "out").exists()


def test_cli_unknown_case(tmp_path, capsys):
    rc = main(["generate", str(ROOT / "models" / "paper.toml"), "--case", "nope", "-o",
               str(tmp_path / "x")])
    assert rc == 1 and "no case 'nope'" in capsys.readouterr().err


def test_cli_targets_file(tmp_path):
    # a ring of equator targets 9 deg apart: every pass sees one
    csv = tmp_path / "t.csv"
    rows = [f"e{i:02d},0.0,{-180 + 9 * i},{1 + i % 2}" for i in range(40)]
    csv.write_text("id,lat,lon,reward\n" + "\n".join(rows) + "\n")
    scen = tmp_path / "s.toml"
    scen.write_text((DATA / "Ok.toml").read_text().replace(
        "horizon = 3600.0", "horizon = 3600.0\nplanning_scenarios = 2\n"
        "evaluation_scenarios = 2"))
    out = tmp_path / "x"
    rc = main(["generate", str(scen), "--targets-file",
               str(csv), "--workers", "1", "-q", "-o", str(out)])
    assert rc == 0
    inst = read_instance(tmp_path / "x.npz")
    assert inst.targets.id[:2] == ("e00", "e01")
    assert inst.targets.reward[:2].tolist() == [1.0, 2.0]
    assert inst.num_collects > 0


def test_cli_bad_targets_file_no_output(tmp_path, capsys):
    csv = tmp_path / "t.csv"
    csv.write_text("id,lat,lon\na,100.0,20.0\n")
    rc = main(["generate", str(DATA / "Ok.toml"), "--targets-file",
               str(csv), "-o", str(tmp_path / "o" / "x")])
    assert rc == 1 and "error:" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
