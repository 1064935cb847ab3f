"""The backends: front ends agree, HiGHS settings, clock, status."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.evaluate import is_feasible
from tasking_opt.plan import Plan
from tasking_opt.solvers import solve
from tasking_opt.solvers.base import SolutionStatus, Termination
from tasking_opt.solvers.milp.backends import highs
from tasking_opt.solvers.milp.backends.highs import solve_highs, solve_status
from tasking_opt.solvers.milp.backends.select import solve_model
from tasking_opt.solvers.milp.formulations.build import build
from tasking_opt.solvers.milp.formulations.model import LinearModel
from tasking_opt.solvers.milp.options import HighsSettings

from ...helpers import tiny_instance


@pytest.mark.parametrize("frontend", ["pyomo", "cvxpy"])
@pytest.mark.parametrize("formulation", ["strong", "pairwise", "clique", "flow"])
def test_front_ends_agree(frontend, formulation):
    inst = tiny_instance(8, 0)
    ref = solve(inst, solver="milp", formulation="strong",
                objective="expected", threads=1, gap=0.0)
    res = solve(inst, solver="milp", formulation=formulation,
                objective="expected", frontend=frontend, threads=1, gap=0.0)
    assert res.objective == pytest.approx(ref.objective, abs=1e-6)
    assert is_feasible(res.plan, inst)


@pytest.mark.parametrize("frontend", ["highs", "pyomo", "cvxpy"])
def test_solve_model_dispatches_to_each_front_end(frontend):
    inst = tiny_instance(6, 2)
    b = build(inst, "clique", "expected")
    ref = solve_highs(b.model, threads=1, gap=0.0)
    out = solve_model(frontend, b.model, HighsSettings(gap=0.0, threads=1),
                      30.0)
    assert out.termination is Termination.OPTIMAL
    assert out.objective == pytest.approx(ref.objective, abs=1e-6)
    assert ("presolve" in out.details) is (frontend == "highs")


def _dense_model(rows_per_column: int) -> LinearModel:
    n = 40
    m = LinearModel()
    m.add_columns("x", n, integer=True)
    rng = np.random.default_rng(0)
    rows = rows_per_column * n // 4  # rows of 4 columns each
    cols = np.concatenate([rng.choice(n, 4, replace=False)
                           for _ in range(rows)])
    m.add_rows("pack", rows, np.repeat(np.arange(rows), 4), cols, 1.0,
               -np.inf, 1.0)
    m.cost = rng.uniform(0.5, 1.0, n)
    return m


@pytest.mark.parametrize("rows_per_column, expected", [(3, "on"), (60, "off")])
def test_auto_presolve_off_on_dense_models(rows_per_column, expected):
    # presolve does not watch the clock on dense models: auto turns it off
    # above PRESOLVE_MAX_NONZEROS_PER_COLUMN
    m = _dense_model(rows_per_column)
    out = solve_highs(m, time_limit=30, threads=1)
    assert out.details["presolve"] == expected
    # its sub-MIP presolves without watching the clock either
    assert out.details["root_reduced_cost_heuristic"] == expected
    assert out.status is SolutionStatus.OPTIMAL
    x = out.values > 0.5
    assert (m.matrix() @ x <= 1).all()


def test_clock_guard_interrupts_highs_and_keeps_its_start(monkeypatch):
    # HiGHS checks its own time limit between phases only; the guard's
    # callbacks stop it inside them. A deadline already past must stop the
    # solve at once, and the warm start must come back as the plan.
    inst, _ = random_instance(300, horizon=8 * 3600.0, seed=3)
    ref = solve(inst, solver="milp", method="direct", threads=1,
                gap=0.0, time_limit=60)
    assert ref.status is SolutionStatus.OPTIMAL
    guard = highs.guard_clock
    monkeypatch.setattr(highs, "guard_clock",
                        lambda h, deadline, stop=None: guard(h, 0.0, stop))
    res = solve(inst, solver="milp", method="direct", threads=1,
                gap=0.0, time_limit=60)
    assert res.termination is Termination.TIME_LIMIT
    assert res.status is SolutionStatus.FEASIBLE
    assert is_feasible(res.plan, inst)
    assert res.objective <= ref.objective + 1e-9
    assert res.bound >= ref.objective - 1e-9


def test_status_mapping():
    import highspy

    K = highspy.HighsModelStatus

    def st(ms, has=True, relax=False, gap=1e-4, mip_gap=0.0, obj=1.0,
           bound=1.0):
        t, s = solve_status(ms, has, relax, gap, mip_gap, obj, bound)
        return t.value, s.value

    assert st(K.kOptimal) == ("optimal", "optimal")
    # within mip_rel_gap but not closed: a gap stop, not a proof
    assert st(K.kOptimal, mip_gap=1e-5, obj=0.9) == ("gap", "feasible")
    assert st(K.kOptimal, mip_gap=1e-5, obj=0.9, gap=0.0) == (
        "optimal", "optimal")
    assert st(K.kOptimal, relax=True, mip_gap=0.5, obj=0.9) == (
        "optimal", "optimal")
    assert st(K.kTimeLimit) == ("time_limit", "feasible")
    assert st(K.kInterrupt, has=False) == ("time_limit", "none")
    assert st(K.kIterationLimit) == ("iteration_limit", "feasible")
    assert st(K.kSolutionLimit) == ("iteration_limit", "feasible")
    assert st(K.kInfeasible, has=False) == ("infeasible", "none")
    assert st(K.kUnboundedOrInfeasible, has=False)[0] == "infeasible"
    assert st(K.kNotset, has=False) == ("unknown", "none")


def test_highs_stops_once_its_plan_reaches_a_known_bound():
    # a day HiGHS proves in seconds: told that any plan worth 0 is
    # proven, it stops at its first incumbent (the empty start), well
    # below the optimum; told the optimum, it stops there with it; told
    # more, it runs to its own proof
    inst, _ = random_instance(300, horizon=8 * 3600.0, seed=3)
    b = build(inst, "clique", "expected")
    ref = solve_highs(b.model, threads=1, gap=0.0)
    assert ref.termination is Termination.OPTIMAL
    empty = b.warm_start(Plan(np.zeros(0, dtype=np.int64)))
    low = solve_highs(b.model, threads=1, gap=0.0, warm_start=empty,
                      stop_at=0.0)
    assert low.termination is not Termination.OPTIMAL
    assert low.objective is not None and low.objective >= 0.0
    assert low.objective < ref.objective - 1.0
    at = solve_highs(b.model, threads=1, gap=0.0, stop_at=ref.objective)
    assert at.objective == pytest.approx(ref.objective, abs=1e-6)
    above = solve_highs(b.model, threads=1, gap=0.0,
                        stop_at=ref.objective + 1.0)
    assert above.termination is Termination.OPTIMAL
    assert above.objective == pytest.approx(ref.objective, abs=1e-6)


def test_runs_with_no_limit_take_any_thread_count_in_turn():
    # HiGHS sizes one task scheduler per thread by its first run: one
    # count after another in the caller's thread would end in an error
    b = build(tiny_instance(6, 2), "clique", "expected")
    outs = [solve_highs(b.model, threads=t, gap=0.0) for t in (1, 2, 1, 2)]
    assert all(o.termination is Termination.OPTIMAL for o in outs)
    assert len({round(o.objective, 9) for o in outs}) == 1
