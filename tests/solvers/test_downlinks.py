"""schedule_downlinks: any plan of collects made flyable under storage,
downlink and battery limits (tasking_opt.solvers.downlinks)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from tasking_opt.engine.synthetic import chain_instance
from tasking_opt.evaluate import is_feasible
from tasking_opt.onboard import (
    Downlinks,
    Eclipses,
    Onboard,
    Resources,
    Stations,
)
from tasking_opt.plan import Plan
from tasking_opt.solvers import solve
from tasking_opt.solvers.downlinks import Battery, schedule_downlinks


def _chain_with_slots(n: int, res: Resources, eclipses=None, slots=True):
    """chain_instance(n) (3-s collects every 10 s, all pointing down, 1-s
    settle) with a 4-s downlink slot in each gap, [10 i + 4, 10 i + 8]."""
    inst = chain_instance(n)
    start = np.arange(n if slots else 0, dtype=float) * 10.0 + 4.0
    los = np.tile([0.0, 0.0, -1.0], (start.size, 1))
    dl = Downlinks(np.zeros(start.size, np.int32),
                   np.zeros(start.size, np.int32), start,
                   start + 4.0, los, los)
    st = Stations(("north",), [70.0], [20.0], [0.0], [5.0])
    ecl = eclipses if eclipses is not None else Eclipses.empty()
    ob = Onboard((res,), st, dl, np.ones((start.size, inst.num_scenarios),
                                         bool), ecl)
    return inst.replace(onboard=ob)


def _storage_path(inst, plan):
    """Storage after each activity, by the rules written out by hand."""
    ob = inst.onboard
    res = ob.resources[0]
    c, d = inst.collects, ob.downlinks
    events = [(c.start[i], "c", i) for i in plan.collects] + \
        [(d.start[j], "d", j) for j in plan.downlinks]
    stored, path = res.initial_storage, []
    for _, kind, i in sorted(events):
        if kind == "c":
            stored += res.data_per_collect(c.end[i] - c.start[i])
        else:
            stored = max(0.0, stored - res.downlink_rate * (d.end[j := i]
                                                             - d.start[j]))
        path.append(stored)
    return np.array(path)


def test_full_storage_drops_the_collects_it_cannot_hold():
    res = Resources(storage_capacity=2.5, collect_data=1.0)
    inst = _chain_with_slots(6, res, slots=False)
    flown = schedule_downlinks(inst, Plan(np.arange(6)))
    # no downlinks: nothing leaves, so two collects fit
    assert flown.collects.tolist() == [0, 1]
    assert flown.downlinks.size == 0
    assert is_feasible(flown, inst)


def test_downlinks_free_the_storage_for_every_collect():
    res = Resources(storage_capacity=1.5, collect_data=1.0,
                    downlink_rate=0.25)  # 4-s slot moves one collect
    inst = _chain_with_slots(6, res)
    flown = schedule_downlinks(inst, Plan(np.arange(6)))
    assert flown.collects.tolist() == list(range(6))
    # a slot after every collect but the last (nothing aboard then? the
    # last collect's data leaves in its own slot)
    assert flown.downlinks.tolist() == list(range(6))
    path = _storage_path(inst, flown)
    assert path.max() <= 1.5 and path.min() >= 0.0
    assert is_feasible(flown, inst)


def test_threshold_waits_for_data_to_build_up():
    res = Resources(storage_capacity=4.0, collect_data=1.0,
                    downlink_rate=0.5)  # a slot moves two collects
    inst = _chain_with_slots(8, res)
    eager = schedule_downlinks(inst, Plan(np.arange(8)))
    patient = schedule_downlinks(inst, Plan(np.arange(8)), threshold=0.4)
    assert len(patient.downlinks) < len(eager.downlinks)
    assert len(patient) == len(eager) == 8
    # taken only with more than 40 % of 4 bits aboard: two collects
    assert (_storage_path(inst, patient).max()) <= 4.0
    with pytest.raises(ValueError, match="threshold"):
        schedule_downlinks(inst, Plan(np.arange(8)), threshold=1.5)


def test_battery_limits_the_imaging():
    # 10 J above the minimum, 2 J per collect (3 s x (1 W imaging -
    # 1/3 W ... no solar): idle 0, imaging 1 W -> 3 J per collect
    res = Resources(battery_capacity=100.0, initial_charge=20.0,
                    minimum_charge=10.0, imaging_power=1.0)
    inst = _chain_with_slots(6, res)
    flown = schedule_downlinks(inst, Plan(np.arange(6)))
    assert flown.collects.tolist() == [0, 1, 2]  # 9 J of the 10
    sunlit = Resources(battery_capacity=100.0, initial_charge=20.0,
                       minimum_charge=10.0, imaging_power=1.0,
                       solar_power=0.5)  # 5 J per 10 s: more than 3
    inst2 = _chain_with_slots(6, sunlit)
    assert len(schedule_downlinks(inst2, Plan(np.arange(6)))) == 6
    # in shadow for the whole day the solar array gives nothing
    dark = _chain_with_slots(6, sunlit, Eclipses([0], [0.0], [70.0]))
    assert schedule_downlinks(dark, Plan(np.arange(6))).collects.tolist() \
        == [0, 1, 2]


def test_battery_advance_caps_at_capacity_and_finds_the_low_point():
    b = Battery(Resources(battery_capacity=10.0, solar_power=2.0),
                np.array([5.0]), np.array([15.0]))
    # full, sunlit 0-5 (capped), shadow 5-15 at -1 W, sunlit 15-20 at +1 W
    q, lo = b.advance(10.0, 0.0, 20.0, 1.0)
    assert (q, lo) == (5.0, 0.0)


def _random_battery(rng):
    n = int(rng.integers(0, 6))
    e = np.sort(rng.uniform(0.0, 1000.0, 2 * n)).reshape(-1, 2)
    res = Resources(battery_capacity=100.0,
                    minimum_charge=float(rng.uniform(0.0, 50.0)),
                    solar_power=float(rng.uniform(0.0, 3.0)),
                    idle_power=float(rng.uniform(0.0, 2.0)),
                    slewing_power=float(rng.uniform(0.0, 4.0)))
    return res, Battery(res, e[:, 0], e[:, 1])


@pytest.mark.parametrize("seed", range(3))
def test_the_reserve_says_what_idling_to_the_end_says(seed):
    rng = np.random.default_rng(seed)
    for _ in range(40):
        res, b = _random_battery(rng)
        t = rng.uniform(0.0, 1000.0, 30)
        q = rng.uniform(0.0, 100.0, 30)
        walked = np.array([b.advance(qi, ti, 1000.0, res.idle_power)[1]
                           for qi, ti in zip(q, t, strict=True)])
        need = b.reserves(t, 1000.0, res.idle_power)
        assert need.tolist() == pytest.approx(
            [b.reserve(ti, 1000.0, res.idle_power) for ti in t])
        clear = np.abs(walked - b.minimum) > 1e-9
        assert ((walked >= b.minimum) == (q >= need))[clear].all()


@pytest.mark.parametrize("seed", range(3))
def test_vectorised_steps_match_the_scalar_walk(seed):
    rng = np.random.default_rng(seed)
    for _ in range(40):
        res, b = _random_battery(rng)
        q0, t0 = float(rng.uniform(0.0, 100.0)), float(rng.uniform(0, 500))
        walk = b.idle_walk(q0, t0, 1000.0, res.idle_power)
        t = rng.uniform(t0, 1000.0, 25)
        scalar = np.array([b.advance(q0, t0, ti, res.idle_power)
                           for ti in t])
        assert walk.charges(t) == pytest.approx(scalar[:, 0], abs=1e-9)
        assert walk.lows(t) == pytest.approx(scalar[:, 1], abs=1e-9)
        # many activities from one state, against follow one at a time
        start = np.sort(rng.uniform(t0 + 5.0, 990.0, 25))
        end = np.minimum(start + rng.uniform(0.0, 60.0, 25), 1000.0)
        slew = rng.uniform(0.0, 5.0, 25)
        load = rng.uniform(0.0, 6.0, 25)
        many = b.follow_many(res, q0, t0, slew, start, end, load, 1000.0)
        one = [b.follow(res, q0, t0, float(sl), float(st), float(en),
                        float(ld), 1000.0)
               for sl, st, en, ld in zip(slew, start, end, load,
                                         strict=True)]
        for m, o in zip(many, one, strict=True):
            if o is None:
                assert np.isnan(m) or abs(m - b.minimum) < 1e-6
            else:
                assert m == pytest.approx(o, abs=1e-9)


def test_a_satellite_at_its_minimum_recharges_before_it_slews_again():
    # slewing (10 W) outdraws the array (8 W): a slew started at the
    # minimum would go below it. c0 leaves the battery at its minimum;
    # the slew to c1 runs just before c1, after the idle time has
    # refilled it, so c1 is flown and the day goes on
    from tests.helpers import tiny_onboard_instance
    inst = tiny_onboard_instance({"battery_capacity": 500.0,
                                  "initial_charge": 400.0,
                                  "minimum_charge": 300.0,
                                  "imaging_power": 25.0,
                                  "slewing_power": 10.0})
    plan = Plan([0, 1])
    assert is_feasible(plan, inst).ok
    assert schedule_downlinks(inst, plan).collects.tolist() == [0, 1]
    from tasking_opt.activities import battery_profile
    p = battery_profile(plan, inst, 0)
    # at the minimum after c0, then charging at 7 W while idle
    assert np.interp([20.0, 21.0], p.time, p.value) == pytest.approx(
        [300.0, 307.0])


def test_without_onboard_the_plan_is_unchanged():
    inst = chain_instance(4)
    plan = Plan(np.arange(4))
    assert schedule_downlinks(inst, plan) is plan


@pytest.mark.parametrize("solver", ["greedy", "milp", "graph", "mdp"])
def test_every_solver_returns_a_flyable_plan(solver):
    res = Resources(storage_capacity=1.5, collect_data=1.0,
                    downlink_rate=0.25)
    inst = _chain_with_slots(6, res)
    r = solve(inst, solver=solver, seed=0)
    assert is_feasible(r.plan, inst)
    assert r.plan.downlinks.size >= 5
    assert r.details["downlinks"]["collects_dropped"] == 0
    full = _chain_with_slots(6, Resources(storage_capacity=2.5,
                                          collect_data=1.0), slots=False)
    r2 = solve(full, solver=solver, seed=0)
    # mdp and milp plan the storage themselves: they take the two
    # collects that fit; the others' plans lose the four it cannot hold
    dropped = 0 if solver in ("mdp", "milp") else 4
    assert len(r2.plan) == 2 and r2.details["downlinks"][
        "collects_dropped"] == dropped
    assert r2.status.value == ("optimal" if solver == "milp"
                               else "feasible")


@pytest.mark.parametrize("seed", range(6))
def test_the_scorer_accepts_every_scheduled_plan(seed):
    """On random days and fleets with tight storage and batteries, every
    scheduled plan is feasible by the shared scorer, and the scheduler
    never drops a collect the limits do not force (without limits the
    collects are kept)."""
    from tasking_opt.engine.synthetic import random_fleet_instance, random_instance

    from ..helpers import ONBOARD_RESOURCES, onboard_instance

    base = (random_instance(40, horizon=3 * 3600.0, seed=seed)[0]
            if seed % 2 == 0 else
            random_fleet_instance(40, 2, horizon=3 * 3600.0, seed=seed)[0])
    plan = solve(base, solver="greedy", seed=0).plan
    # 4 collects fill the store; a collect costs 6 kJ of a 100 kJ margin
    tight = replace(ONBOARD_RESOURCES, storage_capacity=5e9,
                    battery_capacity=3.6e5, initial_charge=2.0e5,
                    minimum_charge=1.0e5, imaging_power=2000.0,
                    solar_power=25.0 + 5 * seed)
    inst = onboard_instance(base, tight, downlinks_per_satellite=6,
                            seed=seed)
    plan = replace(plan, instance_fingerprint=None)
    flown = schedule_downlinks(inst, plan.with_sequences(inst),
                               threshold=0.1 * (seed % 3))
    assert is_feasible(flown, inst), is_feasible(flown, inst).reason
    assert len(flown) < len(plan)  # the limits bite on these days
    loose = onboard_instance(base, Resources(), seed=seed)
    assert len(schedule_downlinks(loose, plan.with_sequences(loose))) == \
        len(plan)


def test_a_store_filled_to_the_bit_holds_its_collects():
    # room for exactly two collects: both kept, and the scorer agrees
    res = Resources(storage_capacity=2.0, collect_data=1.0)
    inst = _chain_with_slots(4, res, slots=False)
    flown = schedule_downlinks(inst, Plan(np.arange(4)))
    assert flown.collects.tolist() == [0, 1]
    assert is_feasible(flown, inst)


def test_a_repair_that_drops_collects_withdraws_the_proof():
    """milp by lns plans the collects only (a decomposition takes no
    resource rows): it proves its collect plan optimal, the repair drops
    four, and the result claims no optimum."""
    full = _chain_with_slots(6, Resources(storage_capacity=2.5,
                                          collect_data=1.0), slots=False)
    r = solve(full, solver="milp", method="lns", seed=0)
    assert r.details["downlinks"]["collects_dropped"] == 4
    assert r.status.value == "feasible"
    assert r.termination.value == "heuristic"
    assert r.bound >= r.objective and len(r.plan) == 2
