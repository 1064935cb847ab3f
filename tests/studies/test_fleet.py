"""The fleet study on a tiny fleet (2 satellites, 2 h, a few targets): one
row per planner and case, feasible plans on both satellites, sane realised
rewards, the robust rows on their K = 100 instance; and the command's
one-line refusals of bad input. The study's tests share one run (about
25 s on two idle cores, 1-2 minutes on loaded ones: generation of 100 + 8
joint draws and the figures dominate), so they are marked slow."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from tasking_opt.cli import main
from tasking_opt.evaluate import is_feasible
from tasking_opt.io import read_evaluation, read_instance, read_plan
from tasking_opt.studies.fleet import (
    FLEET_SOLVERS,
    FleetStudy,
    run_fleet_study,
)

TINY = {
    "horizon": 2 * 3600.0, "evaluation_scenarios": 8,
    "walker": {"pattern": "2/2/0", "inclination": "sun-synchronous",
               "altitude": 500e3, "raan": 0.0, "prefix": "sso"},
    "force_model": {"gravity_degree": 8, "gravity_order": 8,
                    "integrator": "rk4", "step": 10.0,
                    "stm_gravity_degree": 4},
}
CASES = ("sigma-1000m", "sigma-5000m")
TARGETS = 20


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("fleet")
    study = FleetStudy(targets=TARGETS, cases=CASES, overrides=TINY,
                       time_limit=1.0)
    info = run_fleet_study(out, study, workers=1, progress=False,
                           say=lambda s: None)
    return out, info


def _rows(out: Path) -> list[dict[str, str]]:
    with (out / "results.csv").open() as fh:
        return list(csv.DictReader(fh))


@pytest.mark.slow
def test_one_feasible_row_per_planner_and_case(study_dir):
    out, _ = study_dir
    rows = _rows(out)
    got = sorted((r["case"], r["label"]) for r in rows)
    assert got == sorted((c, s.label) for c in CASES for s in FLEET_SOLVERS)
    for r in rows:
        inst = read_instance(out / "instances" / f"{r['instance']}.npz")
        assert inst.num_satellites == 2
        assert is_feasible(read_plan(r["plan"]), inst), r["label"]
        # a target's reward counts once across the fleet
        cap = inst.num_targets * float(inst.targets.reward.max())
        assert 0.0 <= float(r["realised_mean"]) <= cap
        assert float(r["realised_cvar"]) <= float(r["realised_mean"]) + 1e-9


@pytest.mark.slow
def test_robust_rows_plan_on_100_draws_and_share_the_evaluation(study_dir):
    out, _ = study_dir
    rows = _rows(out)
    robust = [r for r in rows if "backups" in r["label"]]
    assert len(robust) == 2 * len(CASES)
    assert all(r["instance"].endswith("-k100") for r in robust)
    d = out / "instances"
    stem = f"fleet-{TARGETS}t-{CASES[0]}"
    big, small = read_instance(d / f"{stem}-k100.npz"), \
        read_instance(d / f"{stem}.npz")
    assert (big.num_scenarios, small.num_scenarios) == (100, 10)
    assert np.array_equal(big.feasible[:, :10], small.feasible)
    assert np.array_equal(read_evaluation(d / f"{stem}.eval.npz").feasible,
                          read_evaluation(d / f"{stem}-k100.eval.npz")
                          .feasible)


@pytest.mark.slow
def test_table_and_figures(study_dir):
    _, info = study_dir
    table = Path(info["tables"]["fleet"]).read_text()
    for s in FLEET_SOLVERS:
        assert table.count(f"| {s.label} |") == len(CASES)
    names = {Path(f).name for f in info["figures"]}
    assert names == {"realised_reward.png", "fleet_timeline.png",
                     "target_map.png"}
    assert all(Path(f).stat().st_size > 0 for f in info["figures"])


@pytest.mark.parametrize("extra, problem", [
    (["--time-limit", "0"], "--time-limit: must be > 0 s"),
    (["--workers", "0"], "--workers: must be >= 1"),
    (["--seed", "-1"], "--seed: must be >= 0"),
])
def test_bad_numbers_are_one_error_line(tmp_path, capsys, extra, problem):
    assert main(["reproduce", "fleet", "-q", "-o", str(tmp_path / "o"),
                 *extra]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") \
        and problem in err[0], err
    assert not (tmp_path / "o").exists()


def test_unknown_study_is_refused(capsys):
    assert main(["reproduce", "fleets", "-o", "x"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "invalid choice: 'fleets'" in err[0]


def test_cli_runs_the_quick_fleet_study_with_its_time_limit(tmp_path,
                                                            monkeypatch,
                                                            capsys):
    import tasking_opt.studies.fleet as fleet

    seen = {}

    def fake(out, study, **kwargs):
        seen.update(study=study, **kwargs)
        table = Path(out) / "table.md"
        table.parent.mkdir(parents=True, exist_ok=True)
        table.write_text("| fleet table |\n")
        return {"tables": {"fleet": str(table)}, "figures": [],
                "timings_s": {"total": 1.0}}

    monkeypatch.setattr(fleet, "run_fleet_study", fake)
    assert main(["reproduce", "fleet", "--quick", "--time-limit", "7",
                 "--seed", "3", "-q", "-o", str(tmp_path / "o")]) == 0
    quick = FleetStudy.quick()
    assert seen["study"].targets == quick.targets < FleetStudy().targets
    assert seen["study"].time_limit == 7.0 != quick.time_limit
    assert (seen["seed"], seen["progress"]) == (3, False)
    assert "| fleet table |" in capsys.readouterr().out
