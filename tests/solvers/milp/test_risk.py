"""The risk objectives by scenario subsets (milp/methods/risk.py): every
subset's bound against every plan and the brute force, the solve against
the brute-force optimum, and its bound at any limit."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.evaluate import is_feasible, realised_rewards
from tasking_opt.plan import Plan
from tasking_opt.solvers import solve
from tasking_opt.solvers.milp.methods.risk import risk_day, worst_scenarios
from tasking_opt.solvers.milp.methods.robust import robust_value
from tasking_opt.solvers.milp.options import MilpOptions

from ...helpers import instance
from ..test_all_solvers import brute_force_optimum
from .brute import all_plans
from .test_robust import SPLIT_DAYS


def _sub_options(opts: MilpOptions) -> MilpOptions:
    return MilpOptions(objective="scenario", max_per_target=max(
        opts.max_per_target, 2))


@pytest.mark.parametrize("objective,alpha,rho", [
    ("cvar", 0.1, 1.0), ("cvar", 0.25, 1.0), ("cvar", 0.35, 1.0),
    ("mean-risk", 0.1, 1.0), ("mean-risk", 0.3, 0.5),
    ("mean-risk", 0.2, 3.0)])
def test_every_subset_bounds_every_plan(objective, alpha, rho):
    # the relaxation: for every plan and every union of sets of at least
    # ceil(alpha K) distinct scenarios, the risk objective is at most the
    # scaled scenario mean of that multiset's day
    inst = instance("tiny_random_1")
    k = inst.num_scenarios
    opts = MilpOptions(objective=objective, max_per_target=2,
                       cvar_alpha=alpha, risk_weight=rho)
    rng = np.random.default_rng(1)
    n = len(worst_scenarios(np.zeros(k), alpha))
    subsets = [np.sort(rng.choice(k, size=s, replace=False))
               for s in (n, n, min(n + 2, k), k)]
    subsets += [np.concatenate(subsets[:2]), np.concatenate(subsets[:3]),
                np.concatenate([subsets[0]] * 3)]
    plans = all_plans(inst)
    for s in subsets:
        day, scale = risk_day(inst, opts, s)
        for p in plans[::7]:
            plan = Plan(p, max_collects_per_target=2)
            assert robust_value(inst, plan, opts) <= scale * robust_value(
                day, plan, _sub_options(opts)) + 1e-9


@pytest.mark.parametrize("objective", ["cvar", "mean-risk"])
def test_the_worst_subset_touches_the_plan(objective):
    # at the plan's own worst scenarios the bound is the plan's value
    # (alpha K whole): the subsets are the dual's supergradients
    inst = instance("tiny_random_1")
    k = inst.num_scenarios
    opts = MilpOptions(objective=objective, max_per_target=2,
                       cvar_alpha=2 / k, risk_weight=1.0)
    for p in all_plans(inst)[::11]:
        plan = Plan(p, max_collects_per_target=2)
        s = worst_scenarios(realised_rewards(plan, inst), opts.cvar_alpha)
        day, scale = risk_day(inst, opts, s)
        if k * opts.risk_weight % len(s) == 0 or objective == "cvar":
            assert robust_value(inst, plan, opts) == pytest.approx(
                scale * robust_value(day, plan, _sub_options(opts)),
                abs=1e-9)


@pytest.mark.parametrize("objective", ["cvar", "mean-risk"])
def test_each_subset_day_bounds_the_brute_force_optimum(objective):
    inst = instance("one_target_two_windows")
    k = inst.num_scenarios
    opts = MilpOptions(objective=objective, max_per_target=2,
                       cvar_alpha=0.2, risk_weight=1.0)
    best = brute_force_optimum(inst, objective, 2)
    n = len(worst_scenarios(np.zeros(k), 0.2))
    for start in range(0, k - n + 1, 2):
        s = np.arange(start, start + n)
        day, scale = risk_day(inst, opts, s)
        assert scale * brute_force_optimum(day, "scenario", 2) >= best - 1e-9


#: the split days of the scenario mean's tests
DAYS = {n: SPLIT_DAYS[n] for n in ("one_target_two_windows", "tiny_random_1",
                                   "rand4s0", "k4h1800s3")}


#: its brute force with backups takes a few seconds: with -m slow
SLOW_DAYS = {"k4h1800s3"}


@pytest.mark.parametrize("name", [
    pytest.param(n, marks=[pytest.mark.slow] if n in SLOW_DAYS else [])
    for n in sorted(DAYS)])
@pytest.mark.parametrize("objective,m", [("cvar", 2), ("mean-risk", 2),
                                         ("cvar", 1)])
def test_risk_by_subsets_reaches_the_brute_force_optimum(name, objective, m):
    inst = DAYS[name]()
    res = solve(inst, solver="milp", objective=objective,
                max_collects_per_target=m, threads=1, risk_rounds="on")
    assert "rounds" in res.details and res.details["rounds"]
    best = brute_force_optimum(inst, objective, m)
    assert is_feasible(res.plan, inst).ok
    assert res.plan.max_collects_per_target == m
    assert res.objective == pytest.approx(best, abs=1e-6)
    assert res.termination.value == "optimal"
    assert res.bound >= best - 1e-6
    for r in res.details["rounds"]:
        assert r["bound"] >= best - 1e-6


def test_risk_bounds_stay_above_the_optimum_at_any_limit():
    from tasking_opt.engine.synthetic import random_instance

    inst = random_instance(40, horizon=3 * 3600.0, seed=4)[0]
    kw = {"solver": "milp", "objective": "cvar", "threads": 1,
          "max_collects_per_target": 2, "risk_rounds": "on"}
    best = solve(inst, components=False, **kw)
    assert best.termination.value == "optimal"
    assert "rounds" not in best.details
    for limit, warm in ((1.0, True), (3.0, False), (None, True)):
        res = solve(inst, time_limit=limit, warm_start=warm, **kw)
        assert "rounds" in res.details
        assert is_feasible(res.plan, inst).ok
        assert res.bound >= best.objective - 1e-6
        assert res.bound >= res.objective - 1e-9
        assert res.objective <= best.objective + 1e-6
        assert res.objective == pytest.approx(robust_value(
            inst, res.plan, MilpOptions(objective="cvar", max_per_target=2)),
            abs=1e-9)


def test_a_rounds_infeasible_plan_is_never_kept():
    # solve_day is the caller's: a plan it returns that the shared scorer
    # rejects (two collects in one window) is reported, not kept
    from tasking_opt.solvers.base import Timer
    from tasking_opt.solvers.milp.backends.highs import HighsOutcome
    from tasking_opt.solvers.milp.methods.components import (
        target_components,
    )
    from tasking_opt.solvers.milp.methods.risk import solve_risk_components

    inst = instance("one_target_two_windows")
    c = inst.collects
    same = [(a, b) for a in range(inst.num_collects)
            for b in range(a + 1, inst.num_collects)
            if c.window[a] == c.window[b] and inst.may_follow(a, b)]
    assert same, "the day needs two collects of one window in a chain"
    bad = Plan(list(same[0]), max_collects_per_target=2)
    assert not is_feasible(bad, inst).ok

    def solve_day(day, init, timer):
        return bad, HighsOutcome(res_term, res_status, None, None, 1e9,
                                 0.0, {})

    from tasking_opt.solvers.base import SolutionStatus, Termination
    res_term, res_status = Termination.TIME_LIMIT, SolutionStatus.FEASIBLE
    opts = MilpOptions(objective="cvar", max_per_target=2)
    plan, out = solve_risk_components(inst, opts, None, Timer(5.0),
                                      target_components(inst), solve_day)
    assert is_feasible(plan, inst).ok
    assert "infeasible" in str(out.details["rounds"][0]["value"])
    assert out.bound >= brute_force_optimum(inst, "cvar", 2) - 1e-9


def test_rounds_off_runs_the_whole_day_capture_milp():
    inst = instance("one_target_two_windows")  # two components
    best = brute_force_optimum(inst, "cvar", 2)
    for setting in ("on", "off"):
        res = solve(inst, solver="milp", objective="cvar", threads=1,
                    max_collects_per_target=2, risk_rounds=setting)
        assert ("rounds" in res.details) == (setting == "on")
        assert res.objective == pytest.approx(best, abs=1e-6)
