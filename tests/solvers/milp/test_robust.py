"""The robust objectives of milp: the capture model against brute force on
every front end, its scenario groups, and its refusals."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.evaluate import cvar, realised_rewards
from tasking_opt.exceptions import SolverError
from tasking_opt.plan import Plan
from tasking_opt.solvers import solve
from tasking_opt.solvers.milp.formulations.objective import scenario_groups

from ...helpers import instance
from ..test_all_solvers import brute_force_optimum

CASES = [("cvar", 1), ("cvar", 2), ("mean-risk", 2), ("scenario", 2)]


def _grid() -> list:
    """Every front end on one day by default (its brute force with backups
    takes about 20 s an objective: those cases run with -m slow, and the
    HiGHS front end covers backups by default on the two smaller days),
    on all three with -m slow."""
    out = []
    for frontend in ("highs", "pyomo", "cvxpy", "cpsat"):
        for name in ("rand5s1", "one_target_two_windows", "tiny_random_1"):
            for objective, m in CASES:
                slow = ((name != "rand5s1" and frontend != "highs")
                        or (name == "rand5s1" and m > 1))
                out.append(pytest.param(
                    frontend, objective, m, name,
                    marks=[pytest.mark.slow] if slow else []))
    return out


@pytest.mark.parametrize("frontend,objective,m,name", _grid())
def test_front_ends_reach_the_brute_force_optimum(frontend, objective, m,
                                                  name):
    inst = instance(name)
    res = solve(inst, solver="milp", objective=objective, frontend=frontend,
                max_collects_per_target=m, threads=1, time_limit=60,
                warm_start=False)
    best = brute_force_optimum(inst, objective, m)
    assert res.objective == pytest.approx(best, abs=1e-6)
    assert res.plan.max_collects_per_target == m
    assert res.bound is None or res.bound >= best - 1e-6


def test_backups_raise_the_scenario_value_where_they_can():
    # X's first pass fails in scenarios 0-1, its second in 2-3: one
    # collect of X earns it half the time, one on each pass always
    feas = np.ones((5, 4), dtype=bool)
    feas[0:2, :2] = False
    feas[3:5, 2:] = False
    inst = instance("one_target_two_windows").replace(feasible=feas)
    one = solve(inst, solver="milp", objective="scenario", threads=1)
    two = solve(inst, solver="milp", objective="scenario", threads=1,
                max_collects_per_target=2)
    assert (one.objective, two.objective) == (1.5, 2.0)
    t = inst.collects.target[two.plan.collects]
    assert np.bincount(t).max() == 2  # the target holds a backup


def test_mean_risk_sits_between_its_ends():
    inst = instance("rand8s0")
    kw = {"solver": "milp", "threads": 1, "max_collects_per_target": 2,
          "warm_start": False}
    mean = solve(inst, objective="scenario", **kw)
    risk = solve(inst, objective="cvar", **kw)
    mid = solve(inst, objective="mean-risk", risk_weight=1.0, **kw)

    def stats(res):
        r = realised_rewards(res.plan, inst)
        return float(r.mean()), cvar(r, 0.1)

    (m0, c0), (m1, c1), (m2, c2) = stats(mean), stats(risk), stats(mid)
    assert m0 >= m2 - 1e-9 and c1 >= c2 - 1e-9
    assert m2 + c2 >= max(m0 + c0, m1 + c1) - 1e-9


def test_scenario_groups_are_exact():
    rng = np.random.default_rng(3)
    feas = rng.random((40, 30)) < 0.7
    target = rng.integers(0, 6, 40)
    gt, sg, rep = scenario_groups(feas, target)
    targets, tloc = np.unique(target, return_inverse=True)
    for i, t in enumerate(targets):
        cols = feas[target == t]
        for k in range(30):
            g = sg[i, k]
            assert gt[g] == t
            assert np.array_equal(cols[:, k], cols[:, rep[g]])
            # a scenario with another pattern is in another group
            other = [j for j in range(30)
                     if not np.array_equal(cols[:, j], cols[:, k])]
            assert all(sg[i, j] != g for j in other)
    assert tloc.shape == target.shape


def test_nominal_with_backups_is_refused():
    inst = instance("chain5")
    with pytest.raises(SolverError, match="scenario objective"):
        solve(inst, solver="milp", objective="nominal",
              max_collects_per_target=2)


@pytest.mark.parametrize("key,value,rule", [
    ("max_collects_per_target", 0, ">= 1"),
    ("max_collects_per_target", -1, ">= 1"),
    ("cvar_alpha", 0.0, r"\(0, 1\]"),
    ("cvar_alpha", 1.5, r"\(0, 1\]"),
    ("risk_weight", -1.0, ">= 0"),
])
def test_bad_settings_get_one_line(key, value, rule):
    with pytest.raises(SolverError, match=rule) as exc:
        solve(instance("chain5"), solver="milp", **{key: value})
    assert "\n" not in str(exc.value)


def test_plan_with_backups_records_its_allowance():
    inst = instance("one_target_two_windows")
    res = solve(inst, solver="milp", objective="cvar",
                max_collects_per_target=3, threads=1)
    assert res.plan.max_collects_per_target == 3
    assert Plan(res.plan.collects).max_collects_per_target == 1


# -- the scenario mean with backups, one capture MILP per component ----------

def _split_day(k: int, horizon: float, seed: int):
    """A tiny synthetic day that splits into conflict components, with
    lone targets of two or more windows (brute force in seconds)."""
    from tasking_opt.engine.synthetic import random_instance

    return random_instance(k, horizon=horizon, seed=seed,
                           window_duration=(30, 80), timing_sigma=(5, 30),
                           collect_step=15.0)[0]


#: tiny days that split (one_target_two_windows and the synthetic ones
#: hold lone targets of several windows, the batched models); the
#: synthetic days' brute forces take 10-30 s, so they run with -m slow
SPLIT_DAYS = {
    "one_target_two_windows": lambda: instance("one_target_two_windows"),
    "rand4s0": lambda: instance("rand4s0"),
    "tiny_random_1": lambda: instance("tiny_random_1"),
    "k4h1800s3": lambda: _split_day(4, 1800.0, 3),
    "k5h1800s2": lambda: _split_day(5, 1800.0, 2),
}
SLOW_SPLIT_DAYS = {"k4h1800s3", "k5h1800s2"}


def _by_components(res) -> bool:
    return res.details.get("bound_source") == "components" or (
        "component_runs" in res.details)


def _check_plan(inst, res, m):
    from tasking_opt.evaluate import is_feasible, score

    assert is_feasible(res.plan, inst).ok
    assert res.plan.max_collects_per_target == m
    value = score(Plan(res.plan.collects, max_collects_per_target=m),
                  inst).expected
    assert value == pytest.approx(res.objective, abs=1e-9)


@pytest.mark.parametrize("name", [
    pytest.param(n, marks=[pytest.mark.slow] if n in SLOW_SPLIT_DAYS
                 else []) for n in sorted(SPLIT_DAYS)])
@pytest.mark.parametrize("warm", [False, True])
def test_scenario_components_reach_the_brute_force_optimum(name, warm):
    inst = SPLIT_DAYS[name]()
    res = solve(inst, solver="milp", objective="scenario",
                max_collects_per_target=2, threads=1, warm_start=warm)
    assert _by_components(res)
    best = brute_force_optimum(inst, "scenario", 2)
    _check_plan(inst, res, 2)
    assert res.objective == pytest.approx(best, abs=1e-9)
    assert res.termination.value == "optimal"
    assert res.bound >= best - 1e-9


@pytest.mark.parametrize("seed,objective,m", [
    (0, "scenario", 2), (1, "scenario", 2), (2, "expected", 2),
    (0, "scenario", 3),
    *(pytest.param(s, o, m, marks=pytest.mark.slow) for s, o, m in (
        (2, "scenario", 2), (0, "expected", 2), (1, "expected", 2),
        (1, "scenario", 3), (2, "scenario", 3)))])
def test_scenario_components_equal_the_whole_day_capture_milp(seed,
                                                              objective, m):
    from tasking_opt.engine.synthetic import random_instance

    inst = random_instance(30, horizon=4 * 3600.0, seed=seed)[0]
    kw = {"solver": "milp", "objective": objective, "threads": 1,
          "max_collects_per_target": m}
    split = solve(inst, **kw)
    whole = solve(inst, components=False, **kw)
    assert _by_components(split) and not _by_components(whole)
    assert split.termination.value == whole.termination.value == "optimal"
    assert split.objective == pytest.approx(whole.objective, abs=1e-6)
    _check_plan(inst, split, m)
    assert split.bound >= whole.objective - 1e-6


def test_component_bounds_stay_above_the_optimum_at_any_limit():
    # with a limit the components keep bounds of their own (or their
    # everything-captured caps where they did not run): their sum never
    # falls below the proven whole-day optimum, nor the plan's value
    from tasking_opt.engine.synthetic import random_instance

    inst = random_instance(120, horizon=6 * 3600.0, seed=4)[0]
    kw = {"solver": "milp", "objective": "scenario", "threads": 1,
          "max_collects_per_target": 2}
    best = solve(inst, components=False, **kw)
    assert best.termination.value == "optimal"
    for limit, warm in ((2.0, True), (4.0, False), (None, True)):
        res = solve(inst, time_limit=limit, warm_start=warm, **kw)
        assert _by_components(res)
        _check_plan(inst, res, 2)
        assert res.bound >= best.objective - 1e-6
        assert res.bound >= res.objective - 1e-9
        assert res.objective <= best.objective + 1e-6


@pytest.mark.parametrize("objective", ["cvar", "mean-risk"])
def test_the_risk_objectives_split_only_by_scenario_subsets(objective):
    # the risk objectives never run the scenario mean's components alone
    # (they couple the components): by scenario subsets where the day
    # splits, else one whole-day capture MILP, both at the optimum
    inst = instance("one_target_two_windows")  # two components
    best = brute_force_optimum(inst, objective, 2)
    for components in (True, False):
        res = solve(inst, solver="milp", objective=objective,
                    max_collects_per_target=2, threads=1,
                    components=components, risk_rounds="on")
        assert ("rounds" in res.details) == components
        assert not _by_components(res)
        assert res.objective == pytest.approx(best, abs=1e-6)


def test_capture_value_is_the_scorers_expected_reward():
    from tasking_opt.evaluate import score
    from tasking_opt.solvers.milp.methods.components import CaptureValue
    from tasking_opt.solvers.milp.methods.robust import capture_bound
    from tasking_opt.solvers.milp.options import MilpOptions

    inst = instance("random8")
    worth = CaptureValue(inst, 3)
    rng = np.random.default_rng(0)
    every = np.arange(inst.num_collects)
    for _ in range(20):
        c = np.sort(rng.choice(every, size=12, replace=False))
        # the scorer counts a target once per scenario: duplicates of a
        # target and its windows do not matter to the value
        want = score(Plan(c, max_collects_per_target=12), inst).expected
        assert worth.value(c) == pytest.approx(want, abs=1e-9)
        assert worth.cap(c) >= worth.value(c[:5]) - 1e-12
    opts = MilpOptions(objective="scenario", max_per_target=3)
    assert worth.cap(every) == pytest.approx(capture_bound(inst, opts))
    assert np.allclose(worth.alone(every),
                       inst.collect_reward * inst.p)


def test_split_start_share_leaves_the_capture_stage_what_fits():
    from tasking_opt.solvers.milp.backends.highs import EXIT_S
    from tasking_opt.solvers.milp.methods.components import (
        NONZEROS_PER_PAIR,
        Split,
    )
    from tasking_opt.solvers.milp.methods.robust import (
        _ROOT_S,
        SPLIT_EXIT_RESERVE,
        SPLIT_NEED_FACTOR,
        SPLIT_START_SHARES,
        split_start_share,
    )

    inst = instance("chain5")  # five lone targets, one collect each
    label = np.arange(5, dtype=np.int64)

    def share(pairs, limit=100.0):
        return split_start_share(inst, Split(5, label, np.asarray(
            pairs, dtype=np.int64)), limit)

    def pairs_for(seconds):
        # conflict pairs of a component needing ``seconds`` (one collect)
        return int((seconds / (SPLIT_NEED_FACTOR * _ROOT_S) - 1)
                   / NONZEROS_PER_PAIR)

    low, high = SPLIT_START_SHARES
    reserve = SPLIT_EXIT_RESERVE * EXIT_S
    assert share([0] * 5, limit=1000.0) == high
    # one component needing 20 s of a 100 s limit: the start gets the rest
    assert share([pairs_for(20.0), 0, 0, 0, 0]) == pytest.approx(
        0.8 - reserve / 100.0, abs=1e-3)
    # a short limit keeps the capture stage its exit reserve
    assert share([0] * 5, limit=2 * reserve) == low
    # one too big for the capture stage: it keeps its start, which gets all
    assert share([pairs_for(800.0), 0, 0, 0, 0], limit=1000.0) == high
    assert share([pairs_for(80.0), 0, 0, 0, 0]) == pytest.approx(
        1.0 - reserve / 100.0, abs=1e-3)
    # many that fit: never below the least share
    assert share([pairs_for(20.0)] * 5) == low
    assert share([0] * 5, limit=float("inf")) == high
