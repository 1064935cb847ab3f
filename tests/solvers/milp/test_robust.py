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
