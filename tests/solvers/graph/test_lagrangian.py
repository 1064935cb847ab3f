"""The graph solver's Lagrangian method against exact optima."""

from __future__ import annotations

import pytest

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.evaluate import is_feasible
from tasking_opt.exceptions import SolverError
from tasking_opt.solvers import solve
from tasking_opt.solvers.base import SolutionStatus
from tasking_opt.solvers.graph import collect_weights

from ..paths.oracles import brute_force, repeat_instance, single_collect_instance


@pytest.mark.parametrize("seed", range(3))
def test_graph_ng_relaxation_bounds_the_optimum(seed: int) -> None:
    """graph with relaxation ng: a feasible plan (the shared scorer) and a
    bound no lower than the MILP's proven optimum."""
    inst = random_instance(12, horizon=1800.0, seed=seed,
                           window_duration=(120.0, 200.0))[0]
    opt = solve(inst, solver="milp", time_limit=60)
    assert opt.status.value == "optimal"
    r = solve(inst, solver="graph", relaxation="ng", iterations=100)
    assert r.details["relaxation"] == "ng"
    assert is_feasible(r.plan, inst)  # the shared scorer's word
    assert r.bound >= opt.objective - 1e-6
    assert r.objective <= opt.objective + 1e-6


def test_graph_ng_needs_the_dp_backend() -> None:

    inst = random_instance(3, horizon=600.0, seed=0)[0]
    with pytest.raises(SolverError, match="'ng' needs backend 'dp'"):
        solve(inst, solver="graph", relaxation="ng", backend="networkx")


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("method", ["paper", "lagrangian"])
def test_one_collect_per_target_is_solved_exactly(seed: int,
                                                  method: str) -> None:
    inst = single_collect_instance(seed)
    opt = brute_force(inst, collect_weights(inst, "expected"))
    res = solve(inst, "graph", method=method)
    assert res.objective == pytest.approx(opt)
    if method == "lagrangian":
        assert res.bound == pytest.approx(opt)
        assert res.status is SolutionStatus.OPTIMAL


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("weights", ["nominal", "expected"])
@pytest.mark.parametrize("relaxation", ["no-return", "plain"])
def test_lagrangian_bound_and_plan_bracket_the_optimum(
        seed: int, weights: str, relaxation: str) -> None:
    inst = repeat_instance(seed)
    opt = brute_force(inst, collect_weights(inst, weights))
    res = solve(inst, "graph", method="lagrangian", weights=weights,
                warm="none", iterations=40, relaxation=relaxation)
    assert is_feasible(res.plan, inst)
    assert res.bound >= opt - 1e-9
    assert res.objective <= opt + 1e-9
    assert res.objective_kind == weights


def test_networkx_backend_matches_the_dp() -> None:
    # equal longest paths may differ on ties, and so may the multipliers
    # after one step: compare the first bound
    inst, _ = random_instance(40, horizon=3600.0, seed=5)
    a = solve(inst, "graph", iterations=1, warm="none", init="zero",
              relaxation="plain")
    b = solve(inst, "graph", iterations=1, warm="none", init="zero",
              backend="networkx")
    assert b.details["relaxation"] == "plain"
    assert a.bound == pytest.approx(b.bound)
    assert is_feasible(b.plan, inst)


def test_no_return_relaxation_bounds_below_the_plain_path() -> None:
    # with lam = 0 the bound is the longest path itself: the no-return
    # chain is a restriction of the plain one, strictly shorter on a busy
    # day (it may not take X, Y, X in one window), and after the
    # subgradient it still bounds the MILP optimum from above
    inst, _ = random_instance(150, horizon=4 * 3600.0, seed=2)
    kw = {"iterations": 1, "warm": "none", "init": "zero"}
    plain = solve(inst, "graph", relaxation="plain", **kw)
    tight = solve(inst, "graph", **kw)
    assert tight.details["relaxation"] == "no-return"
    assert tight.bound < plain.bound - 1e-6
    opt = solve(inst, "milp", gap=0.0, threads=1)
    assert opt.status is SolutionStatus.OPTIMAL
    # from lam = 0 (from the trivial bound both stay there on this day)
    full = solve(inst, "graph", init="zero")
    assert opt.objective - 1e-9 <= full.bound < solve(
        inst, "graph", relaxation="plain", init="zero").bound
    assert is_feasible(full.plan, inst)


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("relaxation", ["no-return", "ng"])
def test_column_generation_lowers_the_bound_to_the_dual(seed, relaxation):
    """dual=colgen: the bound never above the subgradient's, never below
    the brute-force optimum, the master LP at it once converged."""
    inst = repeat_instance(seed)
    best = brute_force(inst, collect_weights(inst, "expected"))
    kw = {"solver": "graph", "relaxation": relaxation, "iterations": 20}
    sub = solve(inst, **kw)
    cg = solve(inst, dual="colgen", **kw)
    assert cg.details["dual"]["converged"]
    assert cg.bound <= sub.bound + 1e-9
    assert cg.bound >= best - 1e-9
    assert cg.details["dual"]["lp"] == pytest.approx(cg.bound, abs=1e-6)
    assert is_feasible(cg.plan, inst).ok
    assert cg.objective == pytest.approx(sub.objective)  # same plan


def test_column_generation_needs_an_exact_path_value() -> None:
    inst = random_instance(3, horizon=600.0, seed=0)[0]
    with pytest.raises(SolverError, match="'colgen' prices"):
        solve(inst, solver="graph", relaxation="plain", dual="colgen")
