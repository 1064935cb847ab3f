"""The ``direct`` method: the Lagrangian bound first, then one MILP."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.fleet import combine
from tasking_opt.engine.synthetic import chain_instance, random_instance
from tasking_opt.evaluate import is_feasible
from tasking_opt.plan import Plan
from tasking_opt.solvers import solve
from tasking_opt.solvers.base import (
    SolutionStatus,
    Termination,
    collect_weights,
)
from tasking_opt.solvers.heuristics.warm_start import heuristic_plan
from tasking_opt.solvers.milp.methods import direct
from tasking_opt.solvers.milp.options import MilpOptions
from tasking_opt.solvers.paths.lagrangian import lagrangian_bound
from tasking_opt.solvers.paths.values import PathValues

from ...helpers import tiny_instance
from ..paths.oracles import brute_force


def test_longest_path_and_lagrangian_bound():
    inst = tiny_instance(6, 2)
    w = collect_weights(inst, "nominal")
    value, path = PathValues(inst).best_path(w)
    assert value == pytest.approx(w[path].sum())
    if path.size > 1:
        assert inst.may_follow(path[:-1], path[1:]).all()
    opt = brute_force(inst, w)
    lag = lagrangian_bound(inst, w, iterations=30)
    assert lag.bound >= opt - 1e-6
    assert is_feasible(Plan(lag.plan), inst)


def test_no_time_for_the_root_means_kicks_not_highs(monkeypatch):
    # when the time left after the build cannot cover HiGHS's root, the
    # MILP is not run: the ejection search gets the time, the bound is the
    # Lagrangian one, and the plan is at least the warm start
    inst, _ = random_instance(300, horizon=8 * 3600.0, seed=3)
    ref = solve(inst, solver="milp", method="direct", threads=1,
                gap=0.0, time_limit=60)
    assert ref.status is SolutionStatus.OPTIMAL
    assert "highs_skipped" not in ref.details
    warm = heuristic_plan(inst, "expected", kicks=0)
    monkeypatch.setattr(direct, "ROOT_S_PER_NONZERO", 1e6)
    res = solve(inst, solver="milp", method="direct", threads=1,
                time_limit=3, initial_plan=warm)
    assert res.details["highs_skipped"] is True
    assert res.details["bound_source"] == "lagrangian"
    assert is_feasible(res.plan, inst)
    w = collect_weights(inst, "expected")
    assert res.objective >= w[warm.collects].sum() - 1e-9
    assert ref.objective - 1e-9 <= res.bound
    assert res.objective <= ref.objective + 1e-9


def test_direct_starts_from_the_lagrangian_plan_without_a_warm_start(
        monkeypatch):
    # no heuristic warm start: the subgradient's best filled path is the
    # start, so even where HiGHS is skipped the plan is not empty
    inst, _ = random_instance(300, horizon=8 * 3600.0, seed=3)
    monkeypatch.setattr(direct, "ROOT_S_PER_NONZERO", 1e6)
    res = solve(inst, solver="milp", method="direct", threads=1,
                time_limit=3, warm_start=False)
    assert res.details["highs_skipped"] is True
    assert is_feasible(res.plan, inst)
    assert res.objective > 0.5 * res.bound


def test_direct_proves_a_warm_start_that_meets_the_lagrangian_bound():
    # every collect may follow every earlier one: the trivial bound (each
    # target at its best collect) is attained by greedy, and the dual
    # proves it before any MILP is built
    inst = chain_instance(12)
    res = solve(inst, solver="milp", method="direct", threads=1)
    assert res.status is SolutionStatus.OPTIMAL
    assert res.details["bound_source"] == "lagrangian"
    assert "rows" not in res.details
    assert res.objective == pytest.approx(res.bound)


@pytest.mark.parametrize("objective", ["nominal", "expected", "scenario"])
def test_direct_lagrangian_bound_is_valid(tiny, objective):
    inst, opt = tiny
    res = solve(inst, solver="milp", method="direct", objective=objective,
                threads=1)
    kind = "nominal" if objective == "nominal" else "expected"
    assert res.details["lagrangian_bound"] >= opt[kind] - 1e-6
    assert res.bound >= opt[kind] - 1e-6
    assert res.objective == pytest.approx(opt[kind], abs=1e-6)


def test_time_limited_direct_bound_is_the_smaller_valid_one():
    # 150 targets in 4 h: proven in ~3 s without a limit, not in 2 s
    inst, _ = random_instance(150, horizon=4 * 3600.0, seed=0)
    exact = solve(inst, solver="milp", objective="expected", threads=1)
    res = solve(inst, solver="milp", method="direct", objective="expected",
                time_limit=2.0, threads=1)
    assert exact.termination == Termination.OPTIMAL
    assert res.bound >= exact.objective - 1e-6
    if "lagrangian_bound" in res.details:
        assert res.bound <= res.details["lagrangian_bound"] + 1e-6


@pytest.mark.parametrize("gate", [0.0, 0.5])
def test_direct_runs_the_ng_relaxation_only_where_it_binds(monkeypatch,
                                                           gate):
    # a busy day whose no-return bound is below the trivial one: with the
    # gate at 0 the ng steps run before the MILP, the MILP still proves
    # the same optimum; with the gate above the day's gaps they do not run
    # (no column generation: it skips the ng steps, its pricing is ng)
    inst = random_instance(60, horizon=6 * 3600.0, seed=7)[0]
    monkeypatch.setattr(direct, "COLGEN_MAX_COLLECTS", 0)
    monkeypatch.setattr(direct, "NG_DIRECT_GAP", 0.5)
    ref = solve(inst, solver="milp", method="direct", threads=1, gap=0.0,
                components=False, warm_start=False)
    assert ref.details["ng_iterations"] == 0
    assert ref.status is SolutionStatus.OPTIMAL
    monkeypatch.setattr(direct, "NG_DIRECT_GAP", gate)
    res = solve(inst, solver="milp", method="direct", threads=1, gap=0.0,
                components=False, warm_start=False, time_limit=30)
    assert (res.details["ng_iterations"] > 0) == (gate == 0.0)
    assert res.status is SolutionStatus.OPTIMAL
    assert res.objective == pytest.approx(ref.objective, abs=1e-6)


def test_lagrangian_dual_bounds_the_optimum(tiny):
    # the function direct runs first, called on its own: a valid bound
    # and a feasible filled plan, with or without the ng stage
    inst, opt = tiny
    w = collect_weights(inst, "expected")
    for ng_time in (0.0, 1.0):
        lag = direct.lagrangian_dual(inst, w, 0.0, 5.0, ng_time)
        assert lag.bound >= opt["expected"] - 1e-6
        assert lag.plan_value <= opt["expected"] + 1e-6
        assert is_feasible(Plan(lag.plan), inst)


def _dense_day(seed: int):
    # twelve targets in ten minutes: windows overlap, the subgradient's
    # bound often stays above the optimum, brute force takes seconds
    return random_instance(12, horizon=600.0, seed=seed, reward="random")[0]


@pytest.mark.parametrize("seed", [4, 8, 10])
def test_column_dual_bounds_the_optimum_and_its_columns_hold_plans(seed):
    # 4 and 10 keep a duality gap (the LP's bound above the optimum), 8
    # closes it
    inst = _dense_day(seed)
    w = collect_weights(inst, "expected")
    opt = brute_force(inst, w)
    lag = direct.lagrangian_dual(inst, w, 0.0, 0.2)
    dual_lag, dual, used = direct.column_dual(inst, w, lag, None, 10.0)
    assert dual_lag.bound >= opt - 1e-6
    assert dual_lag.bound <= lag.bound + 1e-9
    assert dual["converged"] is True
    assert dual["lp"] <= dual_lag.bound + 1e-6
    assert 0 < used.size <= inst.num_collects
    assert np.all(np.diff(used) > 0)
    opts = MilpOptions(time_limit=10.0)
    got = direct.columns_milp(inst, opts, used, None, dual_lag.bound, 10.0)
    assert got is not None and is_feasible(got, inst)
    assert float(w[got.collects].sum()) <= opt + 1e-6
    assert set(got.collects.tolist()) <= set(used.tolist())


@pytest.mark.parametrize("seed", [4, 8, 10])
def test_direct_claims_optimal_by_column_generation_only_at_the_optimum(
        monkeypatch, seed):
    # the subgradient gets no time: column generation is the bound, and
    # where it meets the columns' plan the claim must be the brute-force
    # optimum (elsewhere HiGHS proves it)
    inst = _dense_day(seed)
    opt = brute_force(inst, collect_weights(inst, "expected"))
    monkeypatch.setattr(direct, "LAGRANGIAN_SHARE", 1e-6)
    res = solve(inst, solver="milp", threads=1, time_limit=20)
    assert res.bound >= opt - 1e-6
    assert is_feasible(res.plan, inst)
    assert "dual" in res.details
    assert res.status is SolutionStatus.OPTIMAL
    assert res.objective == pytest.approx(opt, abs=1e-6)
    assert res.details["ng_iterations"] == 0  # column generation's day
    if seed == 8:
        assert res.details["bound_source"] == "column generation"
        assert "rows" not in res.details  # proven before the whole MILP


@pytest.mark.parametrize("seed", [4, 10, 12])
def test_ng_fixing_keeps_every_plan_better_than_the_start(monkeypatch, seed):
    # at column generation's multipliers: the brute-force optimum over the
    # kept collects is the day's, and some collects go
    inst = _dense_day(seed)
    w = collect_weights(inst, "expected")
    opt = brute_force(inst, w)
    lag = direct.lagrangian_dual(inst, w, 0.0, 0.2)
    dual_lag, _, _ = direct.column_dual(inst, w, lag, None, 10.0)
    start = heuristic_plan(inst, "expected", kicks=0)
    monkeypatch.setattr(direct, "FIX_MAX_KEPT", 1.0)
    kept, details = direct.ng_fixing(inst, w, dual_lag, start)
    assert kept is not None and details["kept"] == kept.size
    assert set(start.collects.tolist()) <= set(kept.tolist())
    inside = np.zeros(inst.num_collects, dtype=bool)
    inside[kept] = True
    assert brute_force(inst, np.where(inside, w, -1.0)) == pytest.approx(
        opt, abs=1e-9)
    assert kept.size < inst.num_collects
    assert details["bound"] >= opt - 1e-9


def test_ng_fixing_is_not_run_on_a_fleet():
    inst = _dense_day(4)
    fleet = combine([inst, inst], ["a", "b"])
    w = collect_weights(fleet, "expected")
    lag = direct.lagrangian_dual(fleet, w, 0.0, 0.2)
    kept, details = direct.ng_fixing(fleet, w, lag, Plan(lag.plan))
    assert kept is None and details["reason"] == "no reversed day"


def test_direct_runs_no_column_generation_on_big_days(monkeypatch):
    inst = _dense_day(8)
    monkeypatch.setattr(direct, "LAGRANGIAN_SHARE", 1e-6)
    monkeypatch.setattr(direct, "COLGEN_MAX_COLLECTS",
                        inst.num_collects - 1)
    res = solve(inst, solver="milp", threads=1, time_limit=20)
    assert "dual" not in res.details
    assert res.status is SolutionStatus.OPTIMAL
