"""generate(): determinism, consistency, the CLI's generate and run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tasking_opt.access import find_windows
from tasking_opt.cli import main
from tasking_opt.collects import feasibility
from tasking_opt.generate import generate, trajectories
from tasking_opt.io import read_evaluation, read_instance, write
from tasking_opt.scenario import default_scenario_path, load_scenario

DATA = Path(__file__).resolve().parents[1] / "data" / "scenarios"
ROOT = Path(__file__).resolve().parents[2]
SMALL = {"horizon": 3600.0, "planning_scenarios": 3,
         "evaluation_scenarios": 4,
         "targets": {"source": "random", "count": 300}}


def small(**over):
    """Default scenario cut to 1 h, 300 random targets, K=3, M=4."""
    return load_scenario(default_scenario_path(), **{**SMALL, **over})


@pytest.fixture(scope="module")
def made():
    s = small()
    return s, *generate(s, progress=False, workers=1)


def test_generate_is_byte_identical_twice(made, tmp_path):
    s, inst, ev = made
    inst2, ev2 = generate(s, progress=False, workers=2)
    paths = []
    for i, (a, b) in enumerate(((inst, ev), (inst2, ev2))):
        pa, pb = tmp_path / f"i{i}.npz", tmp_path / f"e{i}.npz"
        write(a, pa), write(b, pb)
        paths.append((pa.read_bytes(), pb.read_bytes()))
    assert paths[0] == paths[1]
    assert read_instance(tmp_path / "i0.npz") == inst
    assert read_evaluation(tmp_path / "e0.npz") == ev


def test_instance_is_consistent_with_its_trajectories(made):
    s, inst, ev = made
    assert inst.num_scenarios == 3 and ev.num_scenarios == 4
    assert inst.num_collects > 50
    assert inst.meta.seed == s.seed
    assert inst.meta.scenario["ensemble"] == "nonlinear"
    assert inst.meta.epoch == "2024-06-01T00:00:00Z"
    traj = trajectories(s, progress=False, workers=1)
    ws = find_windows(traj, inst.targets.lat, inst.targets.lon,
                      inst.targets.alt, max_off_nadir=s.sensor.max_off_nadir,
                      tol=0.01)
    feas = feasibility(inst.collects, ws)
    assert feas[:, 0].all()  # nominal
    assert np.array_equal(feas[:, 1:4], inst.feasible)
    assert np.array_equal(feas[:, 4:], ev.feasible)


def test_seed_changes_scenarios(made):
    s, inst, _ = made
    other, _ = generate(s.replace(seed=1), progress=False, workers=1)
    assert other.targets != inst.targets


def test_linear_generate_runs_and_agrees(made):
    s, inst, ev = made
    lin, lev = generate(s, linear=True, progress=False)
    assert lin.collects == inst.collects  # same nominal
    # 1000 m over 1 h: linear and nonlinear feasibility nearly identical
    assert (lin.feasible != inst.feasible).mean() < 0.01
    assert lin.meta.scenario["ensemble"] == "linear"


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
