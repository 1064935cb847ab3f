"""Backup insertion and the scenario greedy: feasible plans that only ever
gain, backups where they add scenarios."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.evaluate import cvar, is_feasible, realised_rewards
from tasking_opt.plan import Plan
from tasking_opt.solvers import solve
from tasking_opt.solvers.heuristics.backups import (
    insert_backups,
    objective_values,
)
from tasking_opt.solvers.heuristics.greedy import greedy_plan, scenario_greedy

from ...helpers import instance


def _two_pass_day():
    """X's first pass fails in scenarios 0-1, its second in 2-3."""
    feas = np.ones((5, 4), dtype=bool)
    feas[0:2, :2] = False
    feas[3:5, 2:] = False
    return instance("one_target_two_windows").replace(feasible=feas)


def test_objective_values_match_the_scorer():
    rng = np.random.default_rng(0)
    r = rng.random((5, 30)) * 10
    for kind, want in (("scenario", r.mean(axis=1)),
                       ("cvar", [cvar(x, 0.1) for x in r]),
                       ("mean-risk", r.mean(axis=1)
                        + 2 * np.array([cvar(x, 0.1) for x in r]))):
        got = objective_values(r, kind, 0.1, 2.0)
        assert got == pytest.approx(np.asarray(want))


def test_a_backup_is_inserted_where_it_adds_scenarios():
    inst = _two_pass_day()
    got = insert_backups(inst, Plan([0, 2]), 2, "scenario")
    assert is_feasible(got, inst).ok
    assert got.max_collects_per_target == 2
    assert sorted(got.collects.tolist()) == [0, 2, 3]
    assert realised_rewards(got, inst).tolist() == [2.0] * 4


def test_no_backup_where_it_adds_nothing():
    inst = instance("one_target_two_windows")  # collect 1 never fails
    got = insert_backups(inst, Plan([1, 2]), 2, "scenario")
    assert got.collects.tolist() == [1, 2]


@pytest.mark.parametrize("kind", ["scenario", "cvar", "mean-risk"])
@pytest.mark.parametrize("name", ["random60", "rand8s0", "tiny_random_2"])
def test_insertion_keeps_the_plan_feasible_and_never_loses(kind, name):
    inst = instance(name)
    start = greedy_plan(inst, "probability")
    got = insert_backups(inst, start, 2, kind)
    assert is_feasible(got, inst).ok
    assert set(start.collects.tolist()) <= set(got.collects.tolist())
    before = objective_values(realised_rewards(start, inst)[None], kind)[0]
    after = objective_values(realised_rewards(got, inst)[None], kind)[0]
    assert after >= before - 1e-9


def test_scenario_greedy_takes_the_backup():
    inst = _two_pass_day()
    # no look-ahead: X's first pass first, then Y, then X's backup
    plan = scenario_greedy(inst, lookahead=0.0, max_per_target=2)
    assert is_feasible(plan, inst).ok
    assert plan.collects.tolist() == [0, 2, 3]
    one = scenario_greedy(inst, lookahead=0.0)
    assert realised_rewards(plan, inst).mean() > \
        realised_rewards(one, inst).mean()


def test_greedy_refuses_backups_with_another_rule():
    with pytest.raises(Exception, match="rule=scenario"):
        solve(instance("chain5"), solver="greedy",
              max_collects_per_target=2)
