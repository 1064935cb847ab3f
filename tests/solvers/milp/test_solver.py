"""The ``milp`` solver end to end: exact on tiny days, options, files.

Brute force enumerates every feasible plan (chains in time order, one
collect per target) of instances with a few dozen collects; every
formulation and objective must reach its optimum, and every plan must pass
the shared scorer.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from tasking_opt.engine.synthetic import chain_instance, random_instance
from tasking_opt.evaluate import is_feasible, score
from tasking_opt.exceptions import SolverError
from tasking_opt.solvers import solve
from tasking_opt.solvers.base import SolutionStatus, Termination
from tasking_opt.solvers.heuristics.greedy import greedy_plan

from ...helpers import tiny_instance

ROOT = Path(__file__).resolve().parents[3]


@pytest.mark.parametrize("formulation", ["strong", "pairwise", "clique", "flow"])
@pytest.mark.parametrize("objective", ["nominal", "expected", "scenario"])
def test_matches_brute_force(tiny, formulation, objective):
    inst, opt = tiny
    res = solve(inst, solver="milp", formulation=formulation,
                objective=objective, threads=1, gap=0.0)
    want = opt["nominal" if objective == "nominal" else "expected"]
    assert res.termination == Termination.OPTIMAL
    assert res.status == SolutionStatus.OPTIMAL
    assert res.objective == pytest.approx(want, abs=1e-6)
    assert res.bound == pytest.approx(want, abs=1e-5)
    assert is_feasible(res.plan, inst)


def test_milp_cvxpy_registered_name():
    inst = tiny_instance(5, 1)
    a = solve(inst, solver="milp-cvxpy", objective="nominal", threads=1)
    b = solve(inst, solver="milp", objective="nominal", threads=1)
    assert a.details["frontend"] == "cvxpy"
    assert a.objective == pytest.approx(b.objective)


def test_scenario_objective_equals_expected_on_medium_instance():
    inst, _ = random_instance(40, horizon=3 * 3600.0, seed=3)
    e = solve(inst, solver="milp", objective="expected", threads=1, gap=0.0)
    s = solve(inst, solver="milp", objective="scenario", threads=1, gap=0.0)
    assert s.objective == pytest.approx(e.objective, abs=1e-6)
    assert s.objective == pytest.approx(s.score.planning_mean)


def test_initial_plan_is_a_floor():
    inst, _ = random_instance(60, horizon=4 * 3600.0, seed=2)
    init = greedy_plan(inst)
    res = solve(inst, solver="milp", objective="nominal",
                initial_plan=init, threads=1)
    assert res.objective >= score(init, inst).nominal - 1e-9


def test_time_limit_returns_plan_and_bound():
    inst, _ = random_instance(300, horizon=6 * 3600.0, seed=0)
    res = solve(inst, solver="milp", formulation="pairwise",
                objective="expected", time_limit=1.0, threads=1)
    assert res.status in (SolutionStatus.FEASIBLE, SolutionStatus.OPTIMAL)
    assert is_feasible(res.plan, inst)
    assert res.bound is not None
    assert res.bound >= res.objective - 1e-6
    if res.status == SolutionStatus.FEASIBLE:
        assert res.termination == Termination.TIME_LIMIT
    assert res.solver_version.startswith("HiGHS")


def test_export_writes_readable_lp(tmp_path):
    import highspy

    inst = tiny_instance(5, 1)
    out = tmp_path / "m.lp"
    res = solve(inst, solver="milp", export=str(out), threads=1)
    text = out.read_text()
    assert text.lower().startswith(("\\", "max", "obj"))
    assert "bin" in text.lower()
    assert "x_0" in text and "one_per_target_0" in text
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.readModel(str(out))
    h.run()
    assert h.getInfo().objective_function_value == pytest.approx(
        res.objective, abs=1e-6
    )
    assert res.details["export"] == str(out)


def test_export_mps(tmp_path):
    out = tmp_path / "m.mps"
    solve(chain_instance(3), solver="milp", export=str(out))
    assert "ROWS" in out.read_text()


@pytest.mark.parametrize(
    ("kw", "msg"),
    [
        ({"formulation": "cliques"}, "formulation"),
        ({"presolve": "maybe"}, "presolve"),
        ({"objective": "profit"}, "objective"),
        ({"frontend": "gurobi"}, "frontend"),
        ({"method": "magic"}, "method"),
        ({"time_limit": -1}, "'time_limit' of solver 'milp' must be > 0"),
        ({"block": 0}, "block"),
        ({"export": "model.txt"}, ".lp or .mps"),
        ({"method": "lns", "frontend": "pyomo"}, "needs frontend"),
        ({"formulaton": "strong"}, "unknown option"),
    ],
)
def test_bad_options(kw, msg):
    with pytest.raises(SolverError, match=msg):
        solve(chain_instance(3), solver="milp", **kw)


def test_empty_bound_is_finite_for_no_collects():
    res = solve(chain_instance(1), solver="milp", objective="nominal")
    assert res.objective == 1.0
    assert math.isfinite(res.bound)


@pytest.mark.parametrize(
    "name", ["milp-pairwise", "milp-strong", "milp-strong-scenario",
             "milp-flow", "milp-lns"],
)
def test_solver_settings_files_load_and_solve(name):
    from tasking_opt.cli.solve import load_config

    cfg = load_config(ROOT / "models" / "solvers" / f"{name}.toml")
    assert cfg["solver"] == "milp"
    kw = dict(cfg["options"])
    kw["time_limit"] = 5.0
    if kw.get("method") == "lns":
        kw["block"] = 20.0
    res = solve(chain_instance(4), solver="milp", threads=1, **kw)
    assert res.objective == pytest.approx(4.0)


@pytest.mark.slow
def test_day_of_1200_targets_proven_optimal_by_pairwise():
    inst, _ = random_instance(1200, horizon=86400.0, seed=0)
    res = solve(inst, solver="milp", formulation="pairwise",
                objective="expected", threads=1, time_limit=300.0)
    assert res.termination == Termination.OPTIMAL
    assert res.objective == pytest.approx(1180.6, abs=1e-6)


@pytest.mark.parametrize("presolve", ["on", "off"])
def test_presolve_setting_does_not_change_the_optimum(presolve):
    inst = tiny_instance(8, 0)
    ref = solve(inst, solver="milp", method="direct", gap=0.0, threads=1)
    res = solve(inst, solver="milp", method="direct", presolve=presolve,
                gap=0.0, threads=1)
    assert res.status is SolutionStatus.OPTIMAL
    assert res.objective == pytest.approx(ref.objective, abs=1e-9)


def test_auto_solves_small_days_as_one_clique_milp():
    inst = tiny_instance(6, 2)
    res = solve(inst, solver="milp", threads=1)
    assert res.details["method"] == "direct"
    assert res.details["formulation"] == "clique"
    assert res.status is SolutionStatus.OPTIMAL
