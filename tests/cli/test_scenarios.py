"""CLI scenarios: the K x planner table, its files, resuming, and
one-line errors."""

from __future__ import annotations

import csv
from pathlib import Path

from tasking_opt.cli import main

from ..helpers import DATA

PLANNERS = "greedy,greedy:rule=probability@greedy-p"


def _run(out: Path, *extra: str) -> int:
    return main(["scenarios", str(DATA / "random8.npz"), "--k", "2", "10",
                 "--planners", PLANNERS, "--time-limit", "5", "-o",
                 str(out), *extra])


def test_scenarios_writes_table_csv_and_png(tmp_path: Path, capsys):
    out = tmp_path / "sc"
    assert _run(out) == 0
    text = capsys.readouterr().out
    assert "[4/4] K=10 greedy-p" in text and "CVaR 10%" in text
    with (out / "scenario_count.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [(r["k"], r["label"]) for r in rows] == [
        ("2", "greedy"), ("2", "greedy-p"), ("10", "greedy"),
        ("10", "greedy-p")]
    assert {r["num_evaluation"] for r in rows} == {"100"}
    md = (out / "scenario_count.md").read_text()
    assert md.startswith("| K | planner |") and md.count("\n") == 6
    assert (out / "scenario_count.png").read_bytes()[:4] == b"\x89PNG"


def test_scenarios_resumes_from_its_csv(tmp_path: Path, capsys):
    from tasking_opt.studies.scenario_count import COLUMNS

    out = tmp_path / "sc"
    out.mkdir()
    settings = {"greedy": "{}", "greedy-p": '{"rule": "probability"}'}
    with (out / "scenario_count.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLUMNS)
        w.writeheader()
        for k in (2, 10):
            for label in ("greedy", "greedy-p"):
                w.writerow({**dict.fromkeys(COLUMNS, "1"), "k": k,
                            "label": label, "settings": settings[label],
                            "realised_mean": "-7.5", "status": "old"})
    assert _run(out) == 0
    text = capsys.readouterr().out
    assert "[1/4]" not in text  # nothing rerun
    assert text.count("-7.5") == 4


def test_scenarios_refuses_more_k_than_the_instance_has(tmp_path: Path,
                                                        capsys):
    assert main(["scenarios", str(DATA / "random8.npz"), "--k", "300",
                 "--planners", "greedy", "-o", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "300 planning scenarios asked" in err[0]
    assert not (tmp_path / "o").exists()


def test_scenarios_unknown_planner_option_is_one_error(tmp_path: Path,
                                                       capsys):
    assert main(["scenarios", str(DATA / "random8.npz"), "--planners",
                 "greedy:no_such_option=1", "-o", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no_such_option" in err[0]
    assert not (tmp_path / "o").exists()


def test_scenarios_from_a_scenario_file_generates_once(tmp_path: Path,
                                                       capsys):
    from tasking_opt.engine.scenario import default_scenario_path

    text = default_scenario_path().read_text()
    for old, new in (("horizon = 21600.0", "horizon = 1800.0"),
                     ("evaluation_scenarios = 100", "evaluation_scenarios = 3"),
                     ('source = "wrs2"', 'source = "random"')):
        assert old in text
        text = text.replace(old, new)
    toml = tmp_path / "tiny.toml"
    toml.write_text(text)
    args = ["scenarios", str(toml), "--targets", "40", "--k", "1", "2",
            "--planners", "greedy", "--workers", "1", "-q", "-o",
            str(tmp_path / "o")]
    assert main(args) == 0
    assert (tmp_path / "o" / "instance.npz").is_file()
    assert (tmp_path / "o" / "instance.eval.npz").is_file()
    with (tmp_path / "o" / "scenario_count.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["k"] for r in rows] == ["1", "2"]
    assert {r["num_evaluation"] for r in rows} == {"3"}
