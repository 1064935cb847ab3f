"""The rolling horizon, and the ``rolling`` method around it."""

from __future__ import annotations

import pytest

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.evaluate import is_feasible, score
from tasking_opt.plan import Plan
from tasking_opt.solvers import make_params, solve
from tasking_opt.solvers.base import Timer
from tasking_opt.solvers.heuristics.greedy import greedy_plan
from tasking_opt.solvers.milp.methods import lns as lns_method
from tasking_opt.solvers.milp.methods.day import Day
from tasking_opt.solvers.milp.methods.rolling import rolling_horizon
from tasking_opt.solvers.milp.options import HighsSettings, MilpOptions


@pytest.mark.parametrize(
    ("method", "bound"),
    [("rolling", "lagrangian"), ("lns", "lagrangian"), ("lns", "lp")],
)
def test_decomposition_feasible_with_valid_bound(method, bound):
    inst, _ = random_instance(50, horizon=4 * 3600.0, seed=4)
    exact = solve(inst, solver="milp", objective="expected", threads=1,
                  gap=0.0)
    res = solve(inst, solver="milp", objective="expected", method=method,
                block=1200.0, overlap=300.0, time_limit=8.0, threads=1,
                bound=bound)
    assert is_feasible(res.plan, inst)
    assert res.objective <= exact.objective + 1e-6
    assert res.bound >= exact.objective - 1e-6
    assert res.objective >= score(greedy_plan(inst), inst).expected - 1e-9
    if bound == "lagrangian":
        # the bound runs first and its best repaired path seeds the plan
        assert res.details["bound_source"] == "lagrangian"
        assert res.objective >= res.details["lagrangian_plan"] - 1e-6


def test_decomposition_starts_from_the_repaired_path(monkeypatch):
    # no warm start: the rolling horizon is handed the Lagrangian's best
    # repaired path as its start (here it returns it unchanged)
    seen = []

    def spy(day, init, *args):
        seen.append(float(day.w[init].sum()))
        return init

    monkeypatch.setattr(lns_method, "rolling_horizon", spy)
    inst, _ = random_instance(120, horizon=4 * 3600.0, seed=6)
    opts = MilpOptions.from_params(
        make_params("milp", threads=1, time_limit=2.0, method="rolling"))
    dec = lns_method.solve_decomposed(inst, opts, None, Timer(2.0))
    assert seen == [pytest.approx(dec.details["lagrangian_plan"])]
    value = score(dec.plan, inst).expected
    assert is_feasible(dec.plan, inst)
    assert dec.details["lagrangian_plan"] > 0
    assert value >= dec.details["lagrangian_plan"] - 1e-6
    assert dec.bound >= value - 1e-6


def test_rolling_out_of_budget_finishes_with_the_warm_start():
    inst, _ = random_instance(200, horizon=6 * 3600.0, seed=5)
    init = greedy_plan(inst).collects
    day = Day(inst, "expected", "clique", HighsSettings(threads=1))
    # a zero budget: no block is solved, the warm start is the plan
    plan = rolling_horizon(day, init, 1800.0, 300.0, Timer(60.0), 0.0)
    assert is_feasible(Plan(plan), inst)
    assert day.w[plan].sum() >= day.w[init].sum() - 1e-9
    assert day.subsolves == 0
    # a small budget: some blocks solved, the rest from the warm start
    plan = rolling_horizon(day, init, 1800.0, 300.0, Timer(60.0), 0.3)
    assert is_feasible(Plan(plan), inst)
    assert day.subsolves >= 1


def test_rolling_without_a_limit_solves_every_block():
    inst, _ = random_instance(60, horizon=4 * 3600.0, seed=4)
    exact = solve(inst, solver="milp", threads=1, gap=0.0)
    init = greedy_plan(inst).collects
    day = Day(inst, "expected", "clique", HighsSettings(threads=1))
    plan = rolling_horizon(day, init, 1800.0, 300.0, Timer(), 1e9)
    assert is_feasible(Plan(plan), inst)
    assert day.w[init].sum() - 1e-9 <= day.w[plan].sum()
    assert day.w[plan].sum() <= exact.objective + 1e-6
    span = float(day.s_sorted[-1] - day.s_sorted[0])
    assert day.subsolves >= span // 1800.0
