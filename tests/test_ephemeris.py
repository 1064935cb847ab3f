"""The nominal ephemeris: interpolation, geodesy, checks, file round trip."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tasking_opt import io
from tasking_opt.engine.synthetic import random_fleet_instance
from tasking_opt.ephemeris import Ephemeris, ecef_of, geodetic, off_nadir
from tasking_opt.exceptions import InvalidInstanceError

from .helpers import circular_ephemeris, circular_position


def test_hermite_interpolation_is_good_to_metres_at_a_minute():
    eph = circular_ephemeris(2, 3 * 3600.0, step=60.0)
    t = np.linspace(0.0, 3 * 3600.0, 1001)
    for s in range(2):
        got = eph.position_at(s, t)
        err = np.linalg.norm(got - circular_position(s, t, 2), axis=1)
        assert err.max() < 5.0


def test_position_outside_the_samples_is_refused():
    eph = circular_ephemeris(1, 600.0)
    with pytest.raises(ValueError, match="outside the ephemeris"):
        eph.position_at(0, [601.0])
    with pytest.raises(KeyError, match="no samples of satellite 1"):
        eph.position_at(1, [0.0])


def test_geodetic_inverts_ecef_of():
    rng = np.random.default_rng(0)
    lat = rng.uniform(-89, 89, 200)
    lon = rng.uniform(-180, 180, 200)
    h = rng.uniform(-100, 900e3, 200)
    la, lo, hh = geodetic(ecef_of(lat, lon, h))
    np.testing.assert_allclose(la, lat, atol=1e-7)
    np.testing.assert_allclose(lo, lon, atol=1e-9)
    np.testing.assert_allclose(hh, h, atol=1e-3)


def test_off_nadir_of_known_geometry():
    sat = np.array([7e6, 0.0, 0.0])
    assert off_nadir(sat, [6.4e6, 0.0, 0.0]) == pytest.approx(0.0)
    # a target 45 deg off the nadir line, seen from the satellite
    assert off_nadir(sat, [6e6, 1e6, 0.0]) == pytest.approx(45.0)


@pytest.mark.parametrize("change, field", [
    ({"t": [0.0, 0.0]}, "ephemeris.t"),
    ({"t": [0.0, np.nan]}, "ephemeris.t"),
    ({"satellite": [1, 0]}, "ephemeris.satellite"),
    ({"position": np.zeros((2, 2))}, "ephemeris.position"),
])
def test_bad_ephemeris_is_refused_naming_the_field(change, field):
    base = {"satellite": [0, 0], "t": [0.0, 60.0],
            "position": np.ones((2, 3)), "velocity": np.ones((2, 3))}
    with pytest.raises(InvalidInstanceError, match=field.replace(".", r"\.")):
        Ephemeris(**{**base, **change})


def test_one_sample_of_a_satellite_is_refused():
    with pytest.raises(InvalidInstanceError, match="at least two samples"):
        Ephemeris([0, 0, 1], [0.0, 60.0, 0.0], np.ones((3, 3)),
                  np.ones((3, 3)))


def test_an_instance_refuses_an_ephemeris_of_an_unknown_satellite():
    inst, _ = random_fleet_instance(6, 2, horizon=3600.0, seed=0)
    with pytest.raises(InvalidInstanceError, match="ephemeris.satellite"):
        inst.replace(ephemeris=circular_ephemeris(3, 3600.0))


def test_ephemeris_round_trips_through_the_file(tmp_path: Path):
    inst, _ = random_fleet_instance(6, 2, horizon=3600.0, seed=0)
    with_eph = inst.replace(ephemeris=circular_ephemeris(2, 3600.0))
    back = io.read_instance(io.write(with_eph, tmp_path / "a.npz"))
    assert back == with_eph
    assert back.ephemeris == with_eph.ephemeris
    assert back != inst
    # planners never see it: the fingerprint is that of the collects
    assert back.fingerprint == inst.fingerprint


def test_a_file_with_part_of_the_ephemeris_is_refused(tmp_path: Path):
    inst, _ = random_fleet_instance(6, 2, horizon=3600.0, seed=0)
    data = io.instance_to_dict(
        inst.replace(ephemeris=circular_ephemeris(2, 3600.0)))
    del data["arrays"]["ephemeris.velocity"]
    with pytest.raises(InvalidInstanceError,
                       match=r"ephemeris\.velocity.*missing"):
        io.instance_from_dict(data)
