"""Onboard activities of a plan: the merged timeline, the storage and
battery profiles and FIFO delivery per scenario, on the hand-made
instance of :func:`tests.helpers.tiny_onboard_instance`."""

from __future__ import annotations

import doctest
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest

from tasking_opt.activities import (
    COLLECT,
    DOWNLINK,
    battery_profile,
    delivery,
    storage_profile,
    timeline,
)
from tasking_opt.evaluate import is_feasible
from tasking_opt.plan import Plan

from .helpers import tiny_onboard_instance

DOCS = Path(__file__).resolve().parents[1] / "docs"


def test_timeline_merges_collects_and_downlinks_by_start():
    inst = tiny_onboard_instance()
    tl = timeline(Plan([3, 0, 1], downlinks=[0, 4]), inst, 0)
    assert tl.kind.tolist() == [COLLECT, DOWNLINK, COLLECT, DOWNLINK,
                                COLLECT]
    assert tl.index.tolist() == [0, 0, 1, 4, 3]
    assert tl.start.tolist() == [10.0, 40.0, 100.0, 300.0, 400.0]
    # 10 deg between nadir and the station: 1 s settle + 10 s; 1 s settle
    # between two collects at nadir; nothing after the last
    assert tl.slew == pytest.approx([11.0, 11.0, 11.0, 11.0, 0.0])
    assert tl.name(1) == "downlink 0" and tl.name(4) == "collect 3"


def test_storage_profile_steps_at_collect_starts_and_downlink_ends():
    inst = tiny_onboard_instance()
    p = storage_profile(Plan([0, 1], downlinks=[2]), inst, 0)
    assert p.unit == "bit" and p.capacity == 2.5e9
    assert p.time.tolist() == [0.0, 10.0, 10.0, 100.0, 100.0, 170.0, 170.0,
                               500.0]
    assert p.value.tolist() == [0.0, 0.0, 1e9, 1e9, 2e9, 2e9, 0.0, 0.0]


def test_a_downlink_moves_at_most_what_is_stored():
    # a 20 s slot moves 2 Gbit: of 1 Gbit it leaves none (never below 0)
    inst = tiny_onboard_instance()
    p = storage_profile(Plan([0], downlinks=[0, 2]), inst, 0)
    assert p.value.min() == 0.0
    assert p.value[-1] == 0.0
    # of 3 Gbit it leaves 1 Gbit, which the next slot takes
    big = tiny_onboard_instance({"collect_data": 3e9,
                                 "storage_capacity": 5e9})
    p = storage_profile(Plan([0], downlinks=[0, 2]), big, 0)
    assert p.value.tolist() == [0.0, 0.0, 3e9, 3e9, 1e9, 1e9, 0.0, 0.0]


def test_payload_rate_makes_data_in_proportion_to_the_collect():
    inst = tiny_onboard_instance({"collect_data": None, "payload_rate": 4e7})
    p = storage_profile(Plan([0]), inst, 0)
    assert p.value.max() == 4e8  # 10 s at 40 Mbit/s


def test_no_data_modelled_gives_no_storage_profile():
    inst = tiny_onboard_instance({"collect_data": None,
                                  "storage_capacity": None})
    assert storage_profile(Plan([0]), inst, 0) is None
    assert battery_profile(Plan([0]), inst, 0) is not None
    d = delivery(Plan([0, 1]), inst, np.zeros((6, 3), bool))
    assert d.delivered.all() and d.recorded.all()


def _fifo_case():
    """1 Gbit per collect, 2.5 Gbit of storage, 1 Gbit per slot; the plan
    takes c0, c1, c2 and downlinks d0 (after c0) and d4 (after c2)."""
    dfeas = np.ones((6, 4), bool)
    dfeas[0, 1] = False  # scenario 1: d0 fails
    dfeas[4, 2] = False  # scenario 2: d4 fails
    dfeas[:, 3] = False  # scenario 3: every downlink fails
    inst = tiny_onboard_instance({"downlink_rate": 5e7},
                                 downlink_feasible=dfeas)
    return inst, Plan([0, 1, 2], downlinks=[0, 4])


def test_fifo_delivery_per_scenario_with_an_infeasible_downlink():
    inst, plan = _fifo_case()
    assert is_feasible(plan, inst)  # nominally: 1, 0, 1, 2, 1 Gbit
    d = delivery(plan, inst)
    # rows c0, c1, c2; columns the four scenarios
    np.testing.assert_array_equal(d.delivered, [
        [True, True, True, False],    # c0 left with d0, or first with d4
        [True, False, False, False],  # c1 is the oldest d4 finds
        [False, False, False, False],  # c2 waits behind c1
    ])


def test_recordings_are_lost_when_storage_is_full_in_one_scenario():
    inst, plan = _fifo_case()
    d = delivery(plan, inst)
    # without d0, c0 and c1 fill 2 of 2.5 Gbit: c2 does not fit
    np.testing.assert_array_equal(d.recorded, [
        [True, True, True, True],
        [True, True, True, True],
        [True, False, True, False],
    ])


def test_delivery_follows_the_given_downlink_feasibility():
    inst, plan = _fifo_case()
    every = delivery(plan, inst, np.ones((6, 2), bool))
    assert every.delivered.shape == (3, 2)
    assert every.delivered[:, 0].tolist() == [True, True, False]
    with pytest.raises(ValueError, match="num_downlinks=6"):
        delivery(plan, inst, np.ones((5, 2), bool))


def test_initial_storage_leaves_first():
    # 1 Gbit on board at t = 0 is older than c0: d0's 1 Gbit takes it
    inst = tiny_onboard_instance({"downlink_rate": 5e7,
                                  "initial_storage": 1e9})
    d = delivery(Plan([0], downlinks=[0]), inst)
    assert not d.delivered.any() and d.recorded.all()
    d = delivery(Plan([0], downlinks=[0, 2]), inst)
    assert d.delivered.all()


# -- battery -------------------------------------------------------------------
def _brute_force_charge(inst, plan, times, dt=5e-3):
    """Charge at ``times`` by Euler steps of ``dt`` s, each step's load and
    sunlight read off the rules directly."""
    res = inst.onboard.resources[0]
    c, d = inst.collects, inst.onboard.downlinks
    acts = sorted([(c.start[i], c.end[i], res.imaging_power, c.los_start[i],
                    c.los_end[i]) for i in plan.collects]
                  + [(d.start[i], d.end[i], res.downlink_power,
                      d.los_start[i], d.los_end[i]) for i in plan.downlinks],
                  key=lambda a: a[0])
    slew = inst.satellites.slew(0)
    spans = [(a[0], a[1], a[2]) for a in acts]
    for a, b in pairwise(acts):
        spans.append((b[0] - float(slew.slew_time(a[4], b[3])), b[0],
                      res.slewing_power))
    ecl = inst.onboard.eclipses
    charge = res.battery_capacity if res.initial_charge is None \
        else res.initial_charge
    out, t, k = [], 0.0, 0
    targets = sorted(times)
    steps = round(inst.meta.horizon / dt)
    for n in range(steps + 1):
        t = n * dt
        while k < len(targets) and targets[k] <= t + dt / 2:
            out.append(charge)
            k += 1
        mid = t + dt / 2
        load = next((p for a, b, p in spans if a <= mid < b), res.idle_power)
        sun = not any(a <= mid < b for a, b in zip(ecl.start, ecl.end,
                                                  strict=True))
        charge = min(res.battery_capacity,
                     charge + dt * (res.solar_power * sun - load))
    return np.array(out)


def test_battery_profile_matches_a_brute_force_integration():
    inst = tiny_onboard_instance()
    plan = Plan([0, 1, 3], downlinks=[0, 2, 4, 5])
    p = battery_profile(plan, inst, 0)
    assert p.unit == "J" and p.minimum == 200.0
    probe = np.array([15.0, 35.0, 50.0, 73.0, 160.0, 260.0, 310.0, 340.0,
                      405.0, 440.0, 499.0])
    want = _brute_force_charge(inst, plan, probe)
    assert np.interp(probe, p.time, p.value) == pytest.approx(want,
                                                              abs=0.05)


def test_battery_is_capped_at_capacity():
    inst = tiny_onboard_instance()
    p = battery_profile(Plan([0], downlinks=[0]), inst, 0)
    assert p.value.max() == 1000.0
    # after d0, the last activity (60 s, 936 J), it charges at 7 W: full
    # at 60 + 64 / 7 s, then flat until the eclipse (excess solar is lost)
    full = 60.0 + 64.0 / 7.0
    i = int(np.argmin(np.abs(p.time - full)))
    assert p.time[i] == pytest.approx(full) and p.value[i] == 1000.0
    assert np.interp([100.0, 200.0, 249.0], p.time, p.value).tolist() == \
        [1000.0, 1000.0, 1000.0]
    # in shadow it drains at the idle load from a full battery
    assert np.interp(350.0, p.time, p.value) == pytest.approx(900.0)


def test_battery_below_minimum_is_found_during_the_collect():
    inst = tiny_onboard_instance({"imaging_power": 100.0})
    verdict = is_feasible(Plan([0]), inst)
    # from full at 10 s it falls at 92 W: 800 J later, 8.7 s into c0
    assert not verdict
    assert verdict.reason == ("battery of satellite 'sat-0' falls below its "
                              "minimum 200 J at 18.7 s (during collect 0)")
    assert battery_profile(Plan([0]), inst, 0).value.min() == \
        pytest.approx(1000.0 - 92.0 * 10.0)


def test_an_idle_day_in_shadow_can_drain_the_battery():
    inst = tiny_onboard_instance({"idle_power": 3.0},
                                 eclipses=((0.0, 500.0),))
    verdict = is_feasible(Plan([]), inst)
    assert not verdict
    assert "at 266.7 s (before its first activity)" in verdict.reason


# -- the worked example of docs/resources.md runs --------------------------------
def test_the_users_guide_example_runs():
    result = doctest.testfile(str(DOCS / "resources.md"),
                              module_relative=False,
                              optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


def test_brute_force_fifo_helper_sanity():
    """The brute-force FIFO of test_evaluate agrees with the hand-made
    case here (one implementation checks the other)."""
    from .test_evaluate import brute_force_delivered

    inst, plan = _fifo_case()
    np.testing.assert_array_equal(
        brute_force_delivered(inst, plan, inst.onboard.feasible),
        delivery(plan, inst).delivered)
