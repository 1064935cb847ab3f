"""Lagrangian variable fixing: path values, collect bounds, exactness.

Brute force enumerates every feasible plan of tiny instances: no plan may
be worth more than the bound of any collect it uses (so a collect removed
at the incumbent is in no better plan), and the reduced MILP must reach
the true optimum.
"""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.solvers import solve
from tasking_opt.solvers.base import SolutionStatus, collect_weights
from tasking_opt.solvers.milp.backends.highs import solve_highs
from tasking_opt.solvers.milp.formulations.build import build
from tasking_opt.solvers.milp.methods.fixing import (
    collect_upper_bounds,
    fixing_threshold,
    lp_multipliers,
    subgradient,
)
from tasking_opt.solvers.paths.values import PathValues

from ...helpers import TINY
from .brute import all_plans


@pytest.fixture(scope="module", params=sorted(TINY))
def tiny_plans(request):
    """A tiny instance and every feasible plan of it."""
    inst = TINY[request.param]()
    return inst, all_plans(inst)


def test_path_values_are_consistent():
    inst = random_instance(40, horizon=6 * 3600.0, seed=3)[0]
    rng = np.random.default_rng(0)
    pv = PathValues(inst)
    for _ in range(5):
        w = rng.uniform(-0.5, 1.0, inst.num_collects)
        f, g, best, path = pv.values(w)
        assert best == pytest.approx(max(0.0, g.max(), f.max()), abs=1e-9)
        # the no-return path is a tighter relaxation
        assert pv.best_path(w)[0] <= best + 1e-9
        if path.size > 1:
            assert inst.may_follow(path[:-1], path[1:]).all()
        assert float(w[path].sum()) == pytest.approx(best, abs=1e-7)
        # the best path through any collect is at most the longest path,
        # and some collect attains it
        through = f + g - w
        assert through.max() == pytest.approx(max(best, through.max()))
        assert through.max() <= best + 1e-7


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_no_plan_beats_the_bound_of_a_collect_it_uses(tiny_plans, seed):
    inst, plans = tiny_plans
    rng = np.random.default_rng(seed)
    w = collect_weights(inst, "expected")
    tgt = inst.collects.target.astype(np.int64)
    lam = rng.uniform(0, 1, inst.num_targets) * (seed > 0)
    pv = PathValues(inst)
    ub, lag = collect_upper_bounds(pv, w, tgt, lam)
    best = max(float(w[p].sum()) for p in plans)
    assert lag >= best - 1e-7
    for p in plans:
        v = float(w[p].sum())
        assert (ub[p] >= v - 1e-7).all()


def test_subgradient_bound_is_valid(tiny_plans):
    inst, plans = tiny_plans
    w = collect_weights(inst, "nominal")
    tgt = inst.collects.target.astype(np.int64)
    pv = PathValues(inst)
    m = subgradient(pv, w, tgt, inst.num_targets, 0.0, iterations=30)
    best = max(float(w[p].sum()) for p in plans)
    assert m.bound >= best - 1e-7
    assert m.plan_value <= best + 1e-9
    assert len(set(tgt[m.plan].tolist())) == m.plan.size


def test_subgradient_fills_the_gaps_of_its_repaired_paths():
    # given the instance, the first repaired path is completed by
    # fill_gaps: the same plan as filling by hand, worth more than the
    # repair alone on a busy day, and feasible
    from tasking_opt.evaluate import is_feasible
    from tasking_opt.plan import Plan
    from tasking_opt.solvers.heuristics.local_search import fill_gaps
    from tasking_opt.solvers.paths.chains import repair

    inst, _ = random_instance(200, horizon=4 * 3600.0, seed=1)
    w = collect_weights(inst, "expected")
    tgt = inst.collects.target.astype(np.int64)
    pv = PathValues(inst)
    lam = np.zeros(inst.num_targets)
    bare = subgradient(pv, w, tgt, inst.num_targets, 0.0, iterations=1,
                       lam0=lam)
    filled = subgradient(pv, w, tgt, inst.num_targets, 0.0, iterations=1,
                         lam0=lam, instance=inst)
    _, path = pv.best_path(w)
    rep = repair(path, tgt, w)
    assert np.array_equal(bare.plan, rep)
    assert np.array_equal(filled.plan, fill_gaps(inst, rep, w))
    assert filled.plan_value > bare.plan_value + 1e-9
    assert is_feasible(Plan(filled.plan), inst)


@pytest.mark.parametrize("objective", ["nominal", "expected", "scenario"])
@pytest.mark.parametrize("formulation", ["pairwise", "flow", "clique"])
def test_fixing_reaches_the_brute_force_optimum(tiny_plans, objective, formulation):
    inst, plans = tiny_plans
    kind = "expected" if objective == "scenario" else objective
    w = collect_weights(inst, kind)
    best = max(float(w[p].sum()) for p in plans)
    res = solve(inst, solver="milp", method="lagrangian-fixing",
                formulation=formulation, objective=objective,
                time_limit=30, threads=1)
    assert res.status is SolutionStatus.OPTIMAL
    assert res.objective == pytest.approx(best, abs=1e-6)
    assert res.bound >= best - 1e-6


def test_removed_collects_are_in_no_better_plan(tiny_plans):
    inst, plans = tiny_plans
    w = collect_weights(inst, "expected")
    tgt = inst.collects.target.astype(np.int64)
    pv = PathValues(inst)
    m = subgradient(pv, w, tgt, inst.num_targets, 0.0, iterations=50)
    ub, _ = collect_upper_bounds(pv, w, tgt, m.lam)
    inc = m.plan_value
    removed = np.flatnonzero(ub <= inc)
    for p in plans:
        if float(w[p].sum()) > inc + 1e-9:
            assert not np.isin(p, removed).any()


def test_reduced_optimum_equals_full_optimum():
    inst = random_instance(60, horizon=6 * 3600.0, seed=7)[0]
    full = solve(inst, solver="milp", method="direct", time_limit=60,
                 threads=1)
    for form in ("pairwise", "flow", "clique"):
        red = solve(inst, solver="milp-fixing", formulation=form,
                    time_limit=60, threads=1)
        assert red.status is SolutionStatus.OPTIMAL
        assert red.objective == pytest.approx(full.objective, abs=1e-6)
        assert red.details["kept"] <= inst.num_collects


def test_lp_multipliers_attain_the_lp_bound():
    inst = random_instance(60, horizon=6 * 3600.0, seed=7)[0]
    lam = lp_multipliers(inst, 60.0, threads=1)
    assert lam is not None and (lam >= 0).all()
    w = collect_weights(inst, "expected")
    tgt = inst.collects.target.astype(np.int64)
    _, lag = collect_upper_bounds(
        PathValues(inst), w, tgt, lam
    )
    lp = solve_highs(build(inst, "flow", "expected").model, relax=True)
    assert lag == pytest.approx(lp.bound, rel=1e-6)
    res = solve(inst, solver="milp-fixing", fix_multipliers="lp",
                time_limit=60, threads=1)
    assert res.status is SolutionStatus.OPTIMAL


def test_fixing_threshold_respects_ties():
    ub = np.array([5.0, 4.0, 4.0 + 1e-12, 4.0, 3.0, 1.0])
    # three collects tie at 4: a cut may not go through them
    assert fixing_threshold(ub, 0.5, 2, 1e-9) == pytest.approx(4.5)
    assert fixing_threshold(ub, 0.5, 4, 1e-9) == pytest.approx(3.5)
    assert fixing_threshold(ub, 0.5, 10, 1e-9) == 0.5
    # the top group alone is kept even if larger than wanted
    assert fixing_threshold(np.full(4, 2.0), 0.0, 1, 1e-9) == 0.0


@pytest.fixture(scope="module")
def busy_day():
    inst = random_instance(60, horizon=6 * 3600.0, seed=7)[0]
    full = solve(inst, solver="milp", method="direct", time_limit=60,
                 threads=1, gap=0.0)
    assert full.status is SolutionStatus.OPTIMAL
    return inst, full.objective


def test_ng_stage_when_too_many_survive(busy_day):
    # fix_collects=1: no exact reduced MILP fits, so the ng relaxation
    # runs from the converged multipliers; its bound holds, and the plan
    # (the shared scorer checked it) is below it
    inst, opt = busy_day
    res = solve(inst, solver="milp-fixing", fix_collects=1, time_limit=8,
                threads=1, gap=0.0)
    assert res.details["ng_iterations"] >= 1
    assert "harvest_s" not in res.details
    assert res.details["ng_bound"] >= opt - 1e-6
    assert opt - 1e-6 <= res.bound <= res.details["ng_bound"] + 1e-9
    assert res.objective <= opt + 1e-6


def test_harvest_on_the_whole_day_without_the_ng_stage(busy_day,
                                                        monkeypatch):
    # NG_SHARE = 0: HiGHS first runs on the whole day's clique model; its
    # plan and bound are used
    import tasking_opt.solvers.milp.methods.fixing as fixing

    monkeypatch.setattr(fixing, "NG_SHARE", 0.0)
    inst, opt = busy_day
    res = solve(inst, solver="milp-fixing", fix_collects=1, time_limit=60,
                threads=1, gap=0.0)
    assert "harvest_s" in res.details
    assert res.status is SolutionStatus.OPTIMAL
    assert res.objective == pytest.approx(opt, abs=1e-6)


def test_lagrangian_bound_goes_on_with_the_ng_relaxation():
    # no-return steps first, then the ng ones from their multipliers:
    # the bound is no higher, still valid, and the plan feasible
    from tasking_opt.evaluate import is_feasible
    from tasking_opt.plan import Plan
    from tasking_opt.solvers.paths.lagrangian import lagrangian_bound

    inst = random_instance(25, horizon=1800.0, seed=2,
                           window_duration=(120.0, 200.0))[0]
    opt = solve(inst, solver="milp", time_limit=60, gap=0.0)
    assert opt.status is SolutionStatus.OPTIMAL
    w = collect_weights(inst, "expected")
    nr = lagrangian_bound(inst, w, iterations=300)
    both = lagrangian_bound(inst, w, iterations=300, time_limit=5.0,
                            ng=True)
    assert both.iterations > nr.iterations
    assert opt.objective - 1e-6 <= both.bound <= nr.bound + 1e-9
    assert both.plan_value <= opt.objective + 1e-6
    assert is_feasible(Plan(both.plan), inst)


def test_subgradient_refuses_gap_filling_on_a_subset():
    # fill_gaps works on whole-day collect indices: a subset's local
    # indices would be filled as if they were global
    inst, _ = random_instance(40, horizon=3600.0, seed=0)
    w = collect_weights(inst, "expected")
    tgt = inst.collects.target.astype(np.int64)
    idx = np.arange(0, inst.num_collects, 2, dtype=np.int64)
    pv = PathValues(inst, idx)
    with pytest.raises(ValueError, match="whole-day"):
        subgradient(pv, w[idx], tgt[idx], inst.num_targets, 0.0,
                    iterations=1, instance=inst)


def test_fixing_options_object_reaches_the_search(busy_day):
    # the method called with its option objects: one survivor allowed, so
    # the ng stage runs and no reduced MILP is tried; the bound holds
    from tasking_opt.solvers.base import Timer
    from tasking_opt.solvers.milp.methods.fixing import (
        solve_lagrangian_fixing,
    )
    from tasking_opt.solvers.milp.options import (
        FixingOptions,
        HighsSettings,
        LnsOptions,
        MilpOptions,
    )

    inst, opt = busy_day
    opts = MilpOptions(method="lagrangian-fixing", time_limit=8.0,
                       fixing=FixingOptions(iterations=50, collects=1),
                       lns=LnsOptions("clique"),
                       highs=HighsSettings(gap=0.0, threads=1))
    fx = solve_lagrangian_fixing(inst, opts, None, Timer(8.0))
    assert fx.details["ng_iterations"] >= 1
    assert fx.details["reduced"] == {}
    assert fx.bound >= opt - 1e-6
    assert float(collect_weights(inst, "expected")[fx.plan.collects].sum()
                 ) <= opt + 1e-6


def test_ng_stage_without_time_goes_on_to_the_lns_rounds(busy_day,
                                                           monkeypatch):
    # an ng estimate past the time left: the stage is skipped, not the
    # rest of the search (on the 4 x 5,000 fleet day the run stopped there
    # with half its limit left)
    import tasking_opt.solvers.milp.methods.fixing as fixing

    monkeypatch.setattr(fixing, "NG_S_PER_COLLECT", 1e6)
    inst, opt = busy_day
    res = solve(inst, solver="milp-fixing", fix_collects=1, time_limit=8,
                threads=1, gap=0.0)
    assert res.details["skipped"] == "ng"
    assert "ng_iterations" not in res.details
    assert res.details.get("stopped_before") != "ng"
    assert res.details["lns_rounds"] >= 1
    assert opt - 1e-6 <= res.bound
    assert res.objective <= opt + 1e-6


def test_collect_bounds_without_time_fix_nothing(busy_day, monkeypatch):
    # the collect bounds (a forward and a backward pass, 22 s on the fleet
    # day) are not started with less time left: nothing is fixed, and the
    # subgradient's bound stays valid
    import tasking_opt.solvers.milp.methods.fixing as fixing

    monkeypatch.setattr(fixing, "VALUES_S_PER_COLLECT", 1e6)
    inst, opt = busy_day
    res = solve(inst, solver="milp-fixing", time_limit=60, threads=1,
                gap=0.0)
    assert res.details["stopped_before"] == "collect bounds"
    assert res.details["kept"] == inst.num_collects
    assert res.bound is not None and res.bound >= opt - 1e-6
    assert res.objective <= opt + 1e-6


def test_first_multipliers_fill_gaps_until_their_share(busy_day,
                                                         monkeypatch):
    # the gap fills of the first subgradient steps stop at the stage's
    # share of the limit, not at the end of the solve (on the fleet day
    # the first step's fill ran for minutes)
    import time

    import tasking_opt.solvers.milp.methods.fixing as fixing

    seen = []
    real = fixing.subgradient

    def spy(*args, **kwargs):
        seen.append((kwargs["deadline"] - time.monotonic(),
                     kwargs["time_limit"]))
        return real(*args, **kwargs)

    monkeypatch.setattr(fixing, "subgradient", spy)
    inst, _ = busy_day
    solve(inst, solver="milp-fixing", time_limit=600, threads=1, gap=0.0)
    left, budget = seen[0]
    assert budget <= fixing.SUBGRADIENT_SHARE * 600 + 1e-9
    assert left <= budget + 1e-9
