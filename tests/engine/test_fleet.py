"""engine.fleet: one fleet instance from one-satellite instances."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt import io
from tasking_opt.engine.fleet import combine, combine_evaluations
from tasking_opt.engine.synthetic import random_fleet_instance, random_instance
from tasking_opt.exceptions import InvalidInstanceError


@pytest.fixture(scope="module")
def parts():
    a = random_instance(6, horizon=3600.0, seed=2)
    b = random_instance(6, horizon=3600.0, seed=2, slew_rate=2.0, settle=1.0)
    return a, b


def test_combine_stacks_blocks_and_keeps_each_part(parts):
    (a, ea), (b, eb) = parts
    fleet = combine([a, b], ["west", "east"],
                    orbit_sources=["tle", "keplerian"])
    assert fleet.satellites.name == ("west", "east")
    assert fleet.satellites.orbit_source == ("tle", "keplerian")
    assert fleet.satellites.slew(1) == b.slew
    n0 = a.num_collects
    np.testing.assert_array_equal(fleet.collects.start[n0:],
                                  b.collects.start)
    np.testing.assert_array_equal(fleet.collects.window[n0:],
                                  b.collects.window + a.num_windows)
    np.testing.assert_array_equal(fleet.feasible[:n0], a.feasible)
    # the second block's transitions are the part's, shifted
    x, y = np.meshgrid(np.arange(b.num_collects),
                       np.arange(b.num_collects), indexing="ij")
    np.testing.assert_array_equal(fleet.may_follow(x + n0, y + n0),
                                  b.may_follow(x, y))
    ev = combine_evaluations([ea, eb], fleet)
    ev.check_matches(fleet)
    np.testing.assert_array_equal(ev.feasible[n0:], eb.feasible)


def test_combine_of_one_part_keeps_the_fingerprint(parts):
    (a, _), _ = parts
    one = combine([a], ["solo"])
    assert one.fingerprint == a.fingerprint
    assert one.windows == a.windows and one.collects == a.collects


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda a, b: ([a, random_instance(7, horizon=3600.0, seed=2)[0]],
                       ["x", "y"]), "targets"),
        (lambda a, b: ([a, b], ["x"]), "satellites.name"),
        (lambda a, b: ([a, b], ["x", "x"]), "satellites.name"),
        (lambda a, b: ([a, b.replace(feasible=b.feasible[:, :3])],
                       ["x", "y"]), "scenarios.feasible"),
        (lambda a, b: ([], []), "satellites"),
    ],
)
def test_combine_refuses_parts_that_do_not_fit(parts, change, field):
    (a, _), (b, _) = parts
    with pytest.raises(InvalidInstanceError) as info:
        combine(*change(a, b))
    assert info.value.field == field


def test_random_fleet_is_reproducible_and_round_trips(tmp_path):
    inst, ev = random_fleet_instance(6, 2, horizon=3600.0, seed=5)
    again, ev2 = random_fleet_instance(6, 2, horizon=3600.0, seed=5)
    assert inst == again and ev == ev2
    other, _ = random_fleet_instance(6, 2, horizon=3600.0, seed=6)
    assert other.fingerprint != inst.fingerprint
    p = io.write(inst, tmp_path / "f.npz")
    assert io.read_instance(p) == inst
    ev.check_matches(io.read_instance(p))


def test_one_satellite_default_is_todays_instance():
    a, ea = random_instance(6, horizon=3600.0, seed=2)
    b, eb = random_instance(6, horizon=3600.0, seed=2, satellites=1)
    assert a == b and ea == eb
    f, _ = random_instance(6, horizon=3600.0, seed=2, satellites=2)
    assert f.num_satellites == 2
