"""Fleet scenarios: [[satellites]] over the fleet defaults, Walker patterns,
TLE and covariance inputs, the per-satellite random streams."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from tasking_opt.engine.orbit.initial import (
    covariance_factor,
    sample_deviations,
    satellite_streams,
    scenario_streams,
)
from tasking_opt.engine.scenario import (
    R_EARTH,
    Uncertainty,
    load_scenario,
    parse_scenario,
    sun_synchronous_inclination,
    tle_checksum,
)
from tasking_opt.exceptions import InvalidScenarioError

ROOT = Path(__file__).resolve().parents[2]
BASE = {"horizon": 3600.0,
        "orbit": {"epoch": "2024-06-01T00:00:00Z", "altitude": 550e3,
                  "inclination": 90.0},
        "uncertainty": {"position_sigma": 300.0},
        "sensor": {"max_off_nadir": 40.0}}
TLE = ["1 90001U 24001A   24153.00000000  .00000000  00000+0  25000-4 0 "
       "09992",
       "2 90001  97.4000   0.0000 0010000  90.0000   0.0000 15.22000000001"
       "003"]


def fleet(*satellites, **top):
    return parse_scenario({**BASE, **top, "satellites": list(satellites)})


def test_satellites_take_the_top_level_tables_as_defaults():
    s = fleet({"name": "a"},
              {"name": "b", "orbit": {"raan": 90.0},
               "sensor": {"max_off_nadir": 30.0, "collect_duration": 30.0}})
    a, b = s.satellites
    assert s.is_fleet and s.satellite_names == ("a", "b")
    assert a.orbit.elements == (R_EARTH + 550e3, 0.0, 90.0, 0.0, 0.0, 0.0)
    assert b.orbit.elements[3] == 90.0 and b.orbit.elements[2] == 90.0
    assert (a.sensor.max_off_nadir, b.sensor.max_off_nadir) == (40.0, 30.0)
    assert b.sensor.collect_duration == 30.0 and a.sensor.collect_duration \
        == 3.0
    assert a.uncertainty == b.uncertainty
    # the scenario's own tables are the first satellite's
    assert s.orbit == a.orbit and s.sensor == a.sensor


def test_a_satellite_orbit_of_another_kind_drops_the_default_elements():
    s = fleet({"name": "t", "orbit": {"tle": TLE}},
              {"name": "x", "orbit": {"state": [R_EARTH + 6e5, 0, 0, 0,
                                                7560.0, 0]}})
    assert [x.orbit.kind for x in s.satellites] == ["tle", "cartesian"]
    assert s.satellites[0].orbit.propagator == "sgp4"


def test_satellite_scenarios_carry_name_index_and_own_tables():
    s = fleet({"name": "a"}, {"name": "b", "orbit": {"raan": 45.0}})
    one, two = s.satellite_scenarios()
    assert (one.satellite, one.satellite_index) == ("a", 0)
    assert (two.satellite, two.satellite_index) == ("b", 1)
    assert two.orbit.elements[3] == 45.0 and not two.is_fleet
    assert two.horizon == s.horizon and two.targets == s.targets
    d = two.to_dict()
    assert d["satellite"] == "b" and d["satellite_index"] == 1
    assert "satellites" not in d
    assert [x["name"] for x in s.to_dict()["satellites"]] == ["a", "b"]


def test_one_satellite_file_keeps_its_settings_dict():
    s = load_scenario(ROOT / "models" / "paper.toml")
    d = s.to_dict()
    assert not s.is_fleet and s.satellite_scenarios() == (s,)
    for key in ("satellites", "satellite", "satellite_index"):
        assert key not in d
    assert "propagator" not in d["orbit"]
    assert "covariance" not in d["uncertainty"]


def test_walker_delta_geometry():
    s = parse_scenario({**BASE, "walker": {
        "pattern": "53:24/3/1", "altitude": 550e3, "raan": 10.0}})
    el = np.array([x.orbit.elements for x in s.satellites])
    assert len(s.satellites) == 24 and s.satellite_names[:2] == (
        "sat-1-1", "sat-1-2")
    assert np.all(el[:, 2] == 53.0)
    assert sorted(set(el[:, 3])) == [10.0, 130.0, 250.0]
    # plane 2's first satellite is shifted by f * 360 / t = 15 deg
    assert el[8, 5] == pytest.approx(15.0) and el[1, 5] == pytest.approx(45.0)


def test_walker_fields_and_sun_synchronous_inclination():
    from tasking_opt.engine.orbit.frames import brahe

    bh = brahe()
    s = parse_scenario({**BASE, "walker": {
        "t": 4, "p": 4, "f": 0, "altitude": 500e3,
        "inclination": "sun-synchronous"}})
    ref = bh.sun_synchronous_inclination(R_EARTH + 500e3, 0.0,
                                         angle_format=bh.AngleFormat.DEGREES)
    inc = [x.orbit.elements[2] for x in s.satellites]
    assert inc == [pytest.approx(ref, abs=1e-9)] * 4
    assert sun_synchronous_inclination(R_EARTH + 800e3) > ref


def test_tle_checksum_agrees_with_brahe():
    from tasking_opt.engine.orbit.frames import brahe

    bh = brahe()
    assert bh.validate_tle_lines(*TLE)
    assert tle_checksum(TLE[0]) == int(TLE[0][-1])
    for d in range(10):
        line = TLE[0][:68] + str(d)
        ok = d == tle_checksum(TLE[0])
        assert bh.validate_tle_lines(line, TLE[1]) == ok
        if not ok:
            with pytest.raises(InvalidScenarioError, match="bad checksum"):
                fleet({"name": "a", "orbit": {"tle": [line, TLE[1]]}})


def test_tle_catalogue_numbers_must_match():
    l2 = TLE[1][:2] + "90002" + TLE[1][7:68]
    l2 += str(tle_checksum(l2))
    with pytest.raises(InvalidScenarioError,
                       match=r"satellites\[a\]\.orbit\.tle\[1\]: catalogue"):
        fleet({"name": "a", "orbit": {"tle": [TLE[0], l2]}})


COV = np.diag([900.0, 1e4, 400.0, 0.01, 9e-4, 4e-4])
COV[0, 4] = COV[4, 0] = -0.81


def test_covariance_sampling_reproduces_the_matrix():
    unc = Uncertainty("eci", covariance=tuple(map(tuple, COV)))
    x0 = np.array([R_EARTH + 5e5, 0, 0, 0, 7600.0, 0])
    dev = sample_deviations(unc, x0, 40000, 3)
    emp = np.cov(dev.T)
    sd = np.sqrt(np.diag(COV))
    # in units of the sds: every entry within sampling noise (~0.005)
    assert np.abs(emp / np.outer(sd, sd) - COV / np.outer(sd, sd)).max() \
        < 0.03
    corr = emp[0, 4] / math.sqrt(emp[0, 0] * emp[4, 4])
    assert corr == pytest.approx(-0.9, abs=0.01)


def test_singular_covariance_samples_in_its_range():
    c = np.zeros((6, 6))
    c[:3, :3] = [[4e4, 2e4, 0], [2e4, 4e4, 0], [0, 0, 4e4]]
    L = covariance_factor(c)
    assert np.allclose(L @ L.T, c)
    unc = Uncertainty("eci", covariance=tuple(map(tuple, c)))
    dev = sample_deviations(unc, np.array([7e6, 0, 0, 0, 7.5e3, 0]), 500, 1)
    assert np.all(dev[:, 3:] == 0.0) and dev[:, :3].std() > 100.0


def test_rtn_covariance_is_rotated_like_rtn_sigmas():
    x0 = np.array([0.0, R_EARTH + 5e5, 0.0, -7600.0, 0.0, 0.0])
    sig = (10.0, 20.0, 30.0)
    diag = Uncertainty("rtn", covariance=tuple(map(tuple, np.diag(
        np.square((*sig, 0.0, 0.0, 0.0))))))
    axes = Uncertainty("rtn", position_sigma=sig)
    a = sample_deviations(diag, x0, 20000, 5)
    b = sample_deviations(axes, x0, 20000, 5)
    # radial is +y here, along-track -x: the sds land on the same axes
    assert np.allclose(a[:, :3].std(0), b[:, :3].std(0), rtol=0.03)
    assert a[:, 1].std() == pytest.approx(10.0, rel=0.03)
    assert a[:, 0].std() == pytest.approx(20.0, rel=0.03)


def test_satellite_zero_draws_the_single_satellite_streams():
    plan, ev, _ = scenario_streams(7)
    p0, e0 = satellite_streams(7, 0)
    assert np.array_equal(np.random.default_rng(p0).standard_normal(5),
                          np.random.default_rng(plan).standard_normal(5))
    assert np.array_equal(np.random.default_rng(e0).standard_normal(5),
                          np.random.default_rng(ev).standard_normal(5))
    draws = [np.random.default_rng(satellite_streams(7, i)[0])
             .standard_normal(1000) for i in range(4)]
    # independent streams: no two satellites draw alike
    for i in range(4):
        for j in range(i):
            assert abs(np.corrcoef(draws[i], draws[j])[0, 1]) < 0.15
            assert not np.array_equal(draws[i], draws[j])


@pytest.mark.parametrize("name", ["walker", "tle", "covariance"])
def test_fleet_models_load(name):
    s = load_scenario(ROOT / "models" / f"fleet-{name}.toml")
    assert s.is_fleet and len(set(s.satellite_names)) == len(s.satellites)
    assert len(s.satellites) == {"walker": 4, "tle": 4, "covariance": 2}[name]
    if name == "walker":
        raans = sorted(x.orbit.elements[3] for x in s.satellites)
        assert raans == [0.0, 90.0, 180.0, 270.0]
        assert all(x.orbit.elements[0] == R_EARTH + 500e3
                   for x in s.satellites)
    if name == "covariance":
        assert {x.uncertainty.frame for x in s.satellites} == {"rtn", "eci"}
