"""mdp and mcts with onboard resources: storage and charge in the state,
downlinks as actions, every plan feasible by construction."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest

from tasking_opt.activities import battery_profile, storage_profile
from tasking_opt.engine.synthetic import random_fleet_instance, random_instance
from tasking_opt.evaluate import is_feasible, score
from tasking_opt.onboard import Resources
from tasking_opt.plan import Plan
from tasking_opt.solvers import solve
from tasking_opt.solvers.downlinks import schedule_downlinks
from tasking_opt.solvers.mdp import ResourceForward, ResourceModel
from tasking_opt.solvers.mdp.resource_search import ResourceRoot
from tasking_opt.solvers.mdp.resources import Aboard

from ...helpers import ONBOARD_RESOURCES, onboard_instance, tiny_onboard_instance

SOLVERS = ("mdp", "mcts")

#: a storage-bound day's resources: a few collects fill the storage; a
#: collect costs 6 kJ of a 100 kJ battery margin
TIGHT = replace(ONBOARD_RESOURCES, storage_capacity=5e9,
                initial_charge=2.0e5, minimum_charge=1.0e5,
                imaging_power=2000.0, solar_power=40.0)


def _storage_day(seed: int, fleet: bool = False):
    """A 20-target, 2-hour day (or a two-satellite one) without and with
    tight onboard resources."""
    base = (random_fleet_instance(20, 2, horizon=7200.0, seed=seed)[0]
            if fleet else random_instance(20, horizon=7200.0, seed=seed)[0])
    return base, onboard_instance(base, TIGHT, downlinks_per_satellite=6,
                                  seed=seed)


def _repaired(base, inst, solver: str) -> Plan:
    """The solver's plain plan made flyable by the greedy repair."""
    plain = replace(solve(base, solver=solver, seed=0).plan,
                    instance_fingerprint=None)
    return schedule_downlinks(inst, plain.with_sequences(inst))


@pytest.mark.parametrize("solver", SOLVERS)
def test_tiny_day_downlinks_to_take_every_collect(solver):
    # 1 Gbit a collect, 2.5 Gbit of storage: the fourth collect needs a
    # downlink first
    inst = tiny_onboard_instance()
    r = solve(inst, solver=solver, seed=0)
    assert is_feasible(r.plan, inst)
    assert r.plan.collects.tolist() == [0, 1, 2, 3]
    assert r.plan.downlinks.size >= 1
    assert r.details["resources_planned"] is True
    assert r.details["downlinks"] == {
        "scheduled": int(r.plan.downlinks.size), "collects_dropped": 0}
    prof = storage_profile(r.plan, inst, 0)
    assert prof.value.max() <= 2.5e9


@pytest.mark.parametrize("solver", SOLVERS)
def test_without_slots_the_storage_caps_the_collects(solver):
    # no slot works in any scenario: two collects fill the storage
    inst = tiny_onboard_instance(downlink_feasible=np.zeros((6, 4), bool))
    r = solve(inst, solver=solver, seed=0)
    assert is_feasible(r.plan, inst)
    assert len(r.plan.collects) == 2 and r.plan.downlinks.size == 0


@pytest.mark.parametrize("solver", SOLVERS)
def test_storage_bound_days_beat_the_greedy_repair(solver):
    # over three storage-bound days the search with resources in its state
    # earns more than the solver's plain plan repaired by
    # schedule_downlinks (day by day it does not always: on seed 1 it
    # fills the storage with collects the plain plan skips, measured
    # 14.8 against 15.4 for mdp)
    ours, repaired = [], []
    for seed in (1, 2, 3):
        base, inst = _storage_day(seed)
        r = solve(inst, solver=solver, seed=0)
        assert is_feasible(r.plan, inst), is_feasible(r.plan, inst).reason
        assert r.plan.downlinks.size > 0
        rep = _repaired(base, inst, solver)
        # the storage binds: the repair drops collects of the plain plan
        assert len(rep) < len(solve(base, solver=solver, seed=0).plan)
        ours.append(r.objective)
        repaired.append(score(rep, inst).expected)
    assert sum(ours) > sum(repaired)


@pytest.mark.parametrize("solver", SOLVERS)
def test_a_tight_battery_is_respected(solver):
    # 200 J of margin above the minimum, 20 W imaging for 10 s a collect,
    # no sun before t = 350 s: the battery, not the storage, binds
    loose = tiny_onboard_instance({"storage_capacity": None})
    tight = tiny_onboard_instance({"storage_capacity": None,
                                   "initial_charge": 650.0,
                                   "minimum_charge": 200.0,
                                   "solar_power": 0.5},
                                  eclipses=((0.0, 350.0),))
    r_loose = solve(loose, solver=solver, seed=0)
    r = solve(tight, solver=solver, seed=0)
    assert is_feasible(r.plan, tight), is_feasible(r.plan, tight).reason
    assert len(r.plan.collects) < len(r_loose.plan.collects)
    prof = battery_profile(r.plan, tight, 0)
    assert prof.value.min() >= 200.0
    # the plain plan is not flyable on the tight day
    assert not is_feasible(Plan(r_loose.plan.collects), tight)


@pytest.mark.parametrize("solver", SOLVERS)
def test_same_seed_same_plan(solver):
    _, inst = _storage_day(3)
    a = solve(inst, solver=solver, seed=7).plan
    b = solve(inst, solver=solver, seed=7).plan
    assert a.collects.tolist() == b.collects.tolist()
    assert a.downlinks.tolist() == b.downlinks.tolist()


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("order", ["time", "chain"])
def test_fleet_plans_each_satellites_resources(solver, order):
    base, inst = _storage_day(4, fleet=True)
    r = solve(inst, solver=solver, seed=0, fleet_order=order)
    assert is_feasible(r.plan, inst), is_feasible(r.plan, inst).reason
    d = inst.onboard.downlinks
    assert set(d.satellite[r.plan.downlinks].tolist()) == {0, 1}
    assert r.objective >= score(_repaired(base, inst, solver),
                                inst).expected - 1e-9


def _brute_force(inst) -> float:
    """The best expected reward of any feasible plan of the tiny day."""
    best = 0.0
    for nc in range(5):
        for cs in itertools.combinations(range(4), nc):
            for nd in range(7):
                for ds in itertools.combinations(range(6), nd):
                    plan = Plan(list(cs), downlinks=list(ds))
                    if is_feasible(plan, inst):
                        best = max(best, score(plan, inst).expected)
    return best


@pytest.mark.parametrize("resources", [
    {},
    {"storage_capacity": 1.5e9},
    {"initial_charge": 500.0, "solar_power": 2.0},
])
def test_a_search_over_the_whole_day_finds_the_best_plan(resources):
    # half the scenarios miss c1: p < 1 makes the values differ
    feas = np.ones((4, 4), bool)
    feas[1, :2] = False
    inst = tiny_onboard_instance(resources, feasible=feas)
    rm = ResourceModel(inst, horizon=1000.0, downlink_value="zero")
    root = ResourceForward(rm, depth=12, discount=1.0,
                           semi_markov=False).plan()
    plan = Plan(root.collects(), downlinks=root.downlinks())
    assert is_feasible(plan, inst)
    assert score(plan, inst).expected == pytest.approx(_brute_force(inst))


def test_actions_overfilling_the_storage_are_pruned():
    inst = tiny_onboard_instance({"storage_capacity": 1.5e9})
    rm = ResourceModel(inst, horizon=1000.0)
    root = ResourceRoot(rm)
    acts, _, nxt = root.actions()
    assert 0 in acts.tolist()
    root.commit(0, 0, nxt[acts.tolist().index(0)])
    acts, _, _ = root.actions()
    # full after c0: only downlinks (codes 4 + j) until one moves it
    assert acts.size and (acts >= 4).all()


def test_without_limits_the_search_takes_the_plain_plan():
    # resources that model nothing and no useful slot: the plain MDP
    base = random_instance(20, horizon=7200.0, seed=5)[0]
    inst = onboard_instance(base, Resources())
    for solver in ("mdp",):
        plain = solve(base, solver=solver, seed=0).plan
        r = solve(inst, solver=solver, seed=0)
        assert r.details["resources_planned"] is True
        assert r.plan.collects.tolist() == plain.collects.tolist()
        assert r.plan.downlinks.size == 0


@pytest.mark.parametrize("solver", SOLVERS)
def test_a_binding_time_limit_still_covers_the_day_feasibly(solver):
    _, inst = _storage_day(2)
    r = solve(inst, solver=solver, seed=0, time_limit=0.01)
    assert r.termination.value == "time_limit"
    assert r.details["fallback_steps"] > 0
    assert is_feasible(r.plan, inst), is_feasible(r.plan, inst).reason
    assert r.plan.downlinks.size > 0


def test_a_downlink_is_priced_by_the_bits_it_frees():
    inst = tiny_onboard_instance()  # 2.5 Gbit store, 1 Gbit collects
    price = ResourceModel(inst, horizon=1000.0)
    shadow = ResourceModel(inst, horizon=1000.0, downlink_value="shadow")
    zero = ResourceModel(inst, horizon=1000.0, downlink_value="zero")
    d0 = inst.num_collects  # downlink 0 moves 2 Gbit in its 20 s
    one = Aboard(0, 20.0, 1e9, 1000.0)
    two = Aboard(0, 20.0, 2e9, 1000.0)
    # price: per bit moved, however full the store
    assert price.downlink_value(0, one, d0) == pytest.approx(
        0.5 * price.downlink_value(0, two, d0))
    assert price.downlink_value(0, one, d0) > 0.0
    # shadow: that price times the share of the store that is full
    assert shadow.downlink_value(0, one, d0) == pytest.approx(
        price.downlink_value(0, one, d0) * 1e9 / 2.5e9)
    assert zero.downlink_value(0, two, d0) == 0.0
