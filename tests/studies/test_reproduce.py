"""The reproduction on a tiny study: the robust rows plan on their own K
linearised planning scenarios, are scored on the same evaluation set, and
land in the tables and the mean-CVaR figure."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from tasking_opt.io import read_evaluation, read_instance
from tasking_opt.studies.reproduce import SOLVERS, Study, run_study

TINY = {
    "horizon": 2 * 3600.0, "evaluation_scenarios": 8,
    "force_model": {"gravity_degree": 8, "gravity_order": 8, "drag": True,
                    "srp": False, "sun": False, "moon": False,
                    "relativity": False, "integrator": "rk4", "step": 10.0,
                    "stm_gravity_degree": 4},
}


@pytest.mark.slow
def test_tiny_study_with_robust_rows(tmp_path: Path):
    keep = [s for s in SOLVERS if s.label in (
        "greedy", "milp strong, expected", "milp scenario + backups, K=100",
        "milp CVaR10 + backups, K=100")]
    study = Study(targets=(40,), cases=("sigma-1000m",), overrides=TINY,
                  time_limit=10.0, figure_cases=("sigma-1000m",),
                  solvers=tuple(keep))
    info = run_study(tmp_path, study, progress=False, say=lambda s: None)
    inst_dir = tmp_path / "instances"
    base = read_instance(inst_dir / "paper-40t-sigma-1000m.npz")
    k100 = read_instance(inst_dir / "paper-40t-sigma-1000m-k100.npz")
    assert k100.num_scenarios == 100 and base.num_scenarios == 10
    assert k100.collects == base.collects
    ev, ev100 = (read_evaluation(inst_dir / f"{n}.eval.npz") for n in (
        "paper-40t-sigma-1000m", "paper-40t-sigma-1000m-k100"))
    assert (ev.feasible == ev100.feasible).all()
    with (tmp_path / "results.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert {r["label"] for r in rows} == {s.label for s in keep}
    robust = [r for r in rows if r["instance"].endswith("-k100")]
    assert len(robust) == 2 and all(r["realised_cvar"] for r in robust)
    table = (tmp_path / "table3.md").read_text()
    assert "milp CVaR10 + backups, K=100" in table
    assert any(f.endswith("mean_vs_cvar.png") for f in info["figures"])
