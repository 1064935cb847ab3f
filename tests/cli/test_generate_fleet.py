"""generate: K, M and the ensembles from the command line; fleet scenarios
one instance per satellite."""

from __future__ import annotations

from tasking_opt.cli import main
from tasking_opt.io import read_evaluation, read_instance

HEAD = """
name = "f"
horizon = 1200.0
planning_scenarios = 2
evaluation_scenarios = 2
[orbit]
epoch = "2024-06-01T00:00:00Z"
altitude = 550e3
inclination = 90.0
[force_model]
gravity_degree = 4
[uncertainty]
position_sigma = 500.0
[targets]
source = "random"
count = 30
"""


def test_k_m_and_mixed_ensemble_flags(tmp_path):
    scen = tmp_path / "one.toml"
    scen.write_text(HEAD)
    out = tmp_path / "o"
    code = main(["generate", str(scen), "--planning-scenarios", "5",
                 "--evaluation-scenarios", "3", "--planning-ensemble",
                 "linear", "--evaluation-ensemble", "monte-carlo",
                 "--workers", "1", "-q", "-o", str(out)])
    assert code == 0
    inst = read_instance(tmp_path / "o.npz")
    ev = read_evaluation(tmp_path / "o.eval.npz")
    assert (inst.num_scenarios, ev.num_scenarios) == (5, 3)
    assert inst.meta.scenario["ensemble"] == \
        "linear planning, nonlinear evaluation"
    assert inst.meta.scenario["planning_scenarios"] == 5


def test_bad_scenario_count_is_one_line(tmp_path, capsys):
    scen = tmp_path / "one.toml"
    scen.write_text(HEAD)
    code = main(["generate", str(scen), "--planning-scenarios", "0", "-q",
                 "-o", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and err == ["error: --planning-scenarios: must be >= "
                                 "1, got 0"]
    assert not list(tmp_path.glob("o.*"))


def test_fleet_per_satellite_files(tmp_path, capsys):
    scen = tmp_path / "fleet.toml"
    scen.write_text(HEAD + '[walker]\npattern = "90:2/2/0"\n'
                    'altitude = 550e3\n')
    code = main(["generate", str(scen), "--per-satellite", "--linear",
                 "-q", "-o", str(tmp_path / "day")])
    assert code == 0
    a = read_instance(tmp_path / "day-sat-1-1.npz")
    b = read_instance(tmp_path / "day-sat-2-1.npz")
    read_evaluation(tmp_path / "day-sat-2-1.eval.npz")
    assert a.targets == b.targets
    assert a.meta.scenario["satellite"] == "sat-1-1"
    assert b.meta.scenario["satellite"] == "sat-2-1"
    assert "day-sat-2-1.eval.npz" in capsys.readouterr().out


def test_per_satellite_needs_a_fleet(tmp_path, capsys):
    scen = tmp_path / "one.toml"
    scen.write_text(HEAD)
    code = main(["generate", str(scen), "--per-satellite", "-q", "-o",
                 str(tmp_path / "o")])
    assert code == 1
    assert "--per-satellite: the scenario lists no satellites" in \
        capsys.readouterr().err


def test_fleet_file_writes_one_fleet_instance(tmp_path, capsys):
    scen = tmp_path / "fleet.toml"
    scen.write_text(HEAD + '[walker]\npattern = "2/2/0"\ninclination = 90.0'
                    '\naltitude = 550e3\n')
    code = main(["generate", str(scen), "--linear", "-q", "-o",
                 str(tmp_path / "day")])
    assert code == 0
    inst = read_instance(tmp_path / "day.npz")
    ev = read_evaluation(tmp_path / "day.eval.npz")
    assert inst.satellites.name == ("sat-1-1", "sat-2-1")
    assert inst.name == "f-30t-s0"
    assert (inst.num_scenarios, ev.num_scenarios) == (2, 2)
    ev.check_matches(inst)
    assert "day.eval.npz" in capsys.readouterr().out
