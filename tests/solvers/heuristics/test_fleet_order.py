"""Greedy on fleets: decisions in time order across the satellites."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.synthetic import random_fleet_instance, random_instance
from tasking_opt.evaluate import expected_reward, is_feasible, realised_rewards
from tasking_opt.solvers import solve
from tasking_opt.solvers.heuristics.fleet_order import FleetCursors
from tasking_opt.solvers.heuristics.greedy import (
    fleet_completion_order,
    greedy_completion,
    greedy_plan,
)

RULES = ("earliest", "probability", "scenario")


def _fleet():
    # satellite 0's day alone reaches every target: a chain-order plan
    # puts every collect on it
    return random_fleet_instance(12, 2, horizon=3 * 3600.0, seed=1)[0]


def _per_satellite(inst, plan):
    return np.bincount(inst.collect_satellite[plan.collects],
                       minlength=inst.num_satellites)


@pytest.mark.parametrize("rule", RULES)
def test_time_order_uses_every_satellite_where_chain_order_uses_one(rule):
    inst = _fleet()
    chain = solve(inst, "greedy", rule=rule, fleet_order="chain").plan
    time = solve(inst, "greedy", rule=rule).plan
    assert (_per_satellite(inst, chain) > 0).sum() == 1
    assert (_per_satellite(inst, time) > 0).sum() == 2
    for plan in (chain, time):
        assert is_feasible(plan, inst).ok


@pytest.mark.parametrize("rule", RULES)
def test_time_order_plans_are_feasible_on_three_satellites(rule):
    for seed in range(3):
        inst = random_fleet_instance(30, 3, horizon=3 * 3600.0,
                                     seed=seed)[0]
        res = solve(inst, "greedy", rule=rule)
        assert is_feasible(res.plan, inst).ok
        assert (_per_satellite(inst, res.plan) > 0).sum() >= 2
        # one collect per target, the plan in chain order
        targets = inst.collects.target[res.plan.collects]
        assert np.unique(targets).size == targets.size
        sats = inst.collect_satellite[res.plan.collects]
        assert np.all(np.diff(sats) >= 0)


def test_time_order_with_backups_is_feasible():
    inst = random_fleet_instance(20, 2, horizon=3 * 3600.0, seed=2)[0]
    res = solve(inst, "greedy", rule="scenario", max_collects_per_target=2)
    assert is_feasible(res.plan, inst).ok
    assert (_per_satellite(inst, res.plan) > 0).sum() == 2


def test_time_order_greedy_beats_chain_order_on_average():
    # measured on these ten days (20 targets, 3 satellites, 3 h):
    # expected reward mean 20.00 (time) against 19.97 (chain), realised
    # mean on the held-out scenarios 19.67 against 19.25
    exp = {"chain": [], "time": []}
    real = {"chain": [], "time": []}
    for seed in range(10):
        inst, ev = random_fleet_instance(20, 3, horizon=3 * 3600.0,
                                         seed=seed)
        for order in exp:
            plan = greedy_plan(inst, "probability", 60.0, order)
            exp[order].append(expected_reward(plan, inst))
            real[order].append(float(
                realised_rewards(plan, inst, ev.feasible).mean()))
    assert np.mean(exp["time"]) >= np.mean(exp["chain"]) + 0.015
    assert np.mean(real["time"]) >= np.mean(real["chain"]) + 0.2


@pytest.mark.parametrize("rule", RULES)
def test_same_day_same_plan(rule):
    a = solve(_fleet(), "greedy", rule=rule).plan.collects
    b = solve(_fleet(), "greedy", rule=rule).plan.collects
    assert a.tolist() == b.tolist()


@pytest.mark.parametrize("rule", RULES)
def test_one_satellite_plans_do_not_depend_on_the_fleet_order(rule):
    inst = random_instance(60, horizon=4 * 3600.0, seed=5)[0]
    chain = solve(inst, "greedy", rule=rule, fleet_order="chain").plan
    time = solve(inst, "greedy", rule=rule).plan
    assert chain.collects.tolist() == time.collects.tolist()


def test_completion_of_a_greedy_prefix_is_the_greedy_plan():
    inst = _fleet()
    order = fleet_completion_order(inst, [])
    assert fleet_completion_order(inst, order[:5]) == order
    full = greedy_completion(inst, order[:5]).collects
    assert sorted(full.tolist()) == sorted(order)
    assert is_feasible(greedy_completion(inst, order[:5]), inst).ok


def test_cursors_follow_the_prefix_per_satellite():
    inst = _fleet()
    order = fleet_completion_order(inst, [])
    cur = FleetCursors(inst, order)
    sat = inst.collect_satellite
    for s in range(inst.num_satellites):
        own = [a for a in order if sat[a] == s]
        assert cur.cursor[s] == own[-1]
    # nothing can follow a finished plan: every target is taken
    taken = np.zeros(inst.num_targets, dtype=bool)
    taken[inst.collects.target[order]] = True
    left = cur.candidates(lambda x: ~taken[inst.collects.target[x]])
    assert left.size == 0


def test_an_unknown_fleet_order_is_refused():
    with pytest.raises(ValueError, match="fleet order"):
        greedy_plan(_fleet(), "probability", 60.0, "sideways")


def test_local_search_and_warm_start_improve_a_fleet_plan():
    from tasking_opt.solvers.base import collect_weights
    from tasking_opt.solvers.heuristics.local_search import (
        eject_and_insert,
        iterated_ejection,
    )
    from tasking_opt.solvers.heuristics.warm_start import heuristic_plan

    inst = random_fleet_instance(80, 2, horizon=1800.0, seed=3)[0]
    w = collect_weights(inst, "expected")
    start = greedy_plan(inst, "probability")
    for plan in (eject_and_insert(inst, start, w),
                 iterated_ejection(inst, start, w, kicks=5),
                 heuristic_plan(inst, "expected", kicks=2)):
        assert is_feasible(plan.with_sequences(inst), inst).ok
        assert w[plan.collects].sum() >= w[start.collects].sum() - 1e-9
        assert (_per_satellite(inst, plan) > 0).sum() == 2
