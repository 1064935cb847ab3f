"""The satellites table and the satellite axis of an instance: blocks,
chain order and clock, fingerprints, per-satellite agility."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tasking_opt.engine.synthetic import random_fleet_instance, random_instance
from tasking_opt.exceptions import InvalidInstanceError
from tasking_opt.instance import Windows
from tasking_opt.satellites import Satellites
from tasking_opt.transitions import SlewModel

from .helpers import read


@pytest.mark.parametrize(
    ("build", "field", "words"),
    [
        (lambda: Satellites((), [], [], ()), "satellites.name",
         "at least one"),
        (lambda: Satellites(("a", ""), [1, 1], [0, 0], ("tle", "tle")),
         "satellites.name", "non-empty"),
        (lambda: Satellites(("a", "a"), [1, 1], [0, 0], ("tle", "tle")),
         "satellites.name", "'a' repeats"),
        (lambda: Satellites(("a", "b"), [1, 0], [0, 0], ("tle", "tle")),
         "satellites.slew_rate", "satellite 'b'"),
        (lambda: Satellites(("a",), [1], [-1], ("tle",)),
         "satellites.settle_time", ">= 0 s"),
        (lambda: Satellites(("a",), [1, 2], [0], ("tle",)),
         "satellites.slew_rate", "one number per satellite"),
        (lambda: Satellites(("a",), [1], [0], ("gps",)),
         "satellites.orbit_source", "'gps'"),
        (lambda: Satellites("ab", [1, 1], [0, 0], ("tle", "tle")),
         "satellites.name", "one string"),
    ],
)
def test_bad_tables_name_the_field(build, field, words):
    with pytest.raises(InvalidInstanceError) as info:
        build()
    assert info.value.field == field
    assert words in info.value.problem


def test_envelope_bounds_every_satellites_horizon():
    sats = Satellites(("a", "b", "c"), [1.0, 2.0, 0.5], [3.0, 1.0, 2.0],
                      ("keplerian", "tle", "state"))
    env = sats.envelope()
    assert env == SlewModel(0.5, 3.0)
    assert all(env.horizon >= s.horizon for s in sats.slews())
    assert sats.index("b") == 1
    with pytest.raises(KeyError):
        sats.index("d")
    assert sats.take([2, 0]).name == ("c", "a")


def test_windows_sorted_within_each_satellite_only():
    # satellite 1 may start earlier than satellite 0 ends
    Windows([0, 1, 0], [5.0, 9.0, 1.0], [6.0, 10.0, 2.0], [0, 0, 1])
    with pytest.raises(InvalidInstanceError, match="windows.start"):
        Windows([0, 1], [5.0, 1.0], [6.0, 2.0], [1, 1])


def test_one_satellite_instance_is_as_before():
    """Default satellites table, time order, fingerprint of the v2 file."""
    inst, _ = random_instance(8, horizon=3 * 3600.0, seed=3)
    assert inst.num_satellites == 1
    assert inst.satellites.slew(0) == inst.slew
    np.testing.assert_array_equal(
        inst.by_start, np.argsort(inst.collects.start, kind="stable"))
    assert inst.chain_start is inst.collects.start
    assert inst.fingerprint == read("format_v2_random8.npz").fingerprint


def test_slew_must_be_the_satellites_envelope():
    inst = read("fleet2_random8.npz")
    with pytest.raises(InvalidInstanceError, match="envelope"):
        inst.replace(slew=inst.satellites.slew(1))


@pytest.fixture(scope="module")
def fleet():
    return random_fleet_instance(10, 3, horizon=3600.0, seed=4,
                                 slew_rates=[1.0, 2.0, 1.5])[0]


def test_satellites_own_contiguous_blocks(fleet):
    cptr, wptr = fleet.satellite_collect_ptr, fleet.satellite_window_ptr
    assert cptr[0] == 0 and cptr[-1] == fleet.num_collects
    for s in range(3):
        assert (fleet.collect_satellite[cptr[s]:cptr[s + 1]] == s).all()
        assert (fleet.windows.satellite[wptr[s]:wptr[s + 1]] == s).all()
    # every target is seen by every satellite
    for s in range(3):
        block = fleet.collects.target[cptr[s]:cptr[s + 1]]
        assert np.unique(block).size == fleet.num_targets


def test_chain_order_is_satellite_then_start(fleet):
    order = fleet.by_start
    sat = fleet.collect_satellite[order]
    assert (np.diff(sat) >= 0).all()
    start = fleet.collects.start[order]
    same = np.diff(sat) == 0
    assert (np.diff(start)[same] >= 0).all()
    # the chain clock orders the same way, and keeps each block's gaps
    assert (np.diff(fleet.chain_start[order]) >= 0).all()
    gap = fleet.chain_start[fleet.satellite_collect_ptr[1]] - \
        fleet.chain_end[:fleet.satellite_collect_ptr[1]].max()
    assert gap > fleet.meta.horizon + fleet.slew.horizon


def test_later_satellites_follow_earlier_ones_only(fleet):
    cptr = fleet.satellite_collect_ptr
    a = np.arange(cptr[0], cptr[1])
    b = np.arange(cptr[1], cptr[2])
    aa, bb = np.meshgrid(a, b, indexing="ij")
    assert fleet.may_follow(aa, bb).all()
    assert not fleet.may_follow(bb, aa).any()


def test_each_satellite_keeps_its_own_agility(fleet):
    """The fleet's transitions of satellite s are those of its own
    one-satellite instance, built with its own slew model."""
    from tasking_opt.engine.agility import physical_may_follow
    c = fleet.collects
    cptr = fleet.satellite_collect_ptr
    for s in range(3):
        idx = np.arange(cptr[s], cptr[s + 1])
        aa, bb = np.meshgrid(idx, idx, indexing="ij")
        phys = physical_may_follow(fleet.satellites.slew(s), c.end[aa],
                                   c.los_end[aa], c.start[bb],
                                   c.los_start[bb])
        np.testing.assert_array_equal(fleet.may_follow(aa, bb), phys)


def test_fleet_fingerprint_names_the_satellites(fleet):
    renamed = fleet.replace(satellites=dataclasses.replace(
        fleet.satellites, name=("x", "y", "z")))
    assert renamed.fingerprint != fleet.fingerprint
    assert renamed != fleet
