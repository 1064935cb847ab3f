"""Orbit engine: frames, propagation sanity, determinism, linear ensemble."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tasking_opt.engine.orbit.frames import brahe, epoch_of, time_grid
from tasking_opt.engine.orbit.initial import (
    initial_state,
    rtn_basis,
    sample_deviations,
    sample_initial_states,
    scenario_streams,
)
from tasking_opt.engine.orbit.linear import linear_ensemble
from tasking_opt.engine.orbit.propagate import (
    propagate,
    propagate_eci,
    to_trajectories,
)
from tasking_opt.engine.scenario import (
    GM_EARTH,
    R_EARTH,
    default_scenario_path,
    load_scenario,
    parse_scenario,
)

TWO_BODY = {
    "gravity_degree": 0, "drag": False, "srp": False, "sun": False,
    "moon": False, "relativity": False, "integrator": "rk4", "step": 10.0,
}


def scenario(**over):
    return load_scenario(default_scenario_path(), **over)


@pytest.fixture(scope="module")
def nominal_2h():
    """Default scenario over 2 h: scenario, initial state and brahe
    propagator (20x20, full Table 1 terms)."""
    bh = brahe()
    from tasking_opt.engine.orbit.forces import (
        force_config,
        parameters,
        propagation_config,
    )

    s = scenario(horizon=7200.0)
    x0 = initial_state(s)
    e0 = epoch_of(s.orbit.epoch)
    prop = bh.NumericalOrbitPropagator(
        e0, x0, propagation_config(s.force), force_config(s.force),
        parameters(s.spacecraft))
    prop.propagate_to(e0 + s.horizon)
    return s, x0, prop


def test_two_body_conserves_energy_and_has_kepler_period():
    a = R_EARTH + 550e3
    period = 2 * math.pi * math.sqrt(a**3 / GM_EARTH)
    s = scenario(horizon=2 * period, force_model=TWO_BODY, grid_step=5.0)
    x0 = initial_state(s)
    x = propagate_eci(s, x0[None])[0]
    r = np.linalg.norm(x[:, :3], axis=1)
    energy = 0.5 * (x[:, 3:] ** 2).sum(1) - GM_EARTH / r
    assert np.ptp(energy) / abs(energy[0]) < 1e-9
    # one full revolution later the satellite is back where it started
    t = time_grid(s.horizon, s.grid_step)
    back = np.interp(period, t, x[:, 0]), np.interp(period, t, x[:, 2])
    assert abs(back[0] - x0[0]) < 50.0 and abs(back[1] - x0[2]) < 50.0


def test_nominal_550km_polar_orbit_is_sane(nominal_2h):
    s, x0, _ = nominal_2h
    traj = propagate(s, x0[None], workers=1, progress=False)
    r = np.linalg.norm(traj.r[0], axis=1)
    assert r.min() > 6.90e6 and r.max() < 6.96e6  # ~550 km altitude
    # period from successive ascending equator crossings (ECI z)
    z = np.einsum("tji,tj->ti", traj.eci_to_ecef, traj.r[0])[:, 2]
    up = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))
    tc = traj.t[up] - z[up] * (traj.t[up + 1] - traj.t[up]) / (
        z[up + 1] - z[up])
    assert np.diff(tc)[0] / 60 == pytest.approx(95.6, abs=0.3)
    # polar: the ground track reaches both poles
    lat = np.degrees(np.arcsin(traj.r[0][:, 2] / r))
    assert lat.max() > 89 and lat.min() < -89


def test_trajectories_agree_with_brahe_off_grid(nominal_2h):
    """Hermite state_at and ecef_to_eci against brahe at off-grid times."""
    bh = brahe()
    s, _x0, prop = nominal_2h
    t = time_grid(s.horizon, s.grid_step)
    e0 = epoch_of(s.orbit.epoch)
    x = np.asarray(prop.states_eci([e0 + float(v) for v in t]))
    traj = to_trajectories(s, x[None])
    rng = np.random.default_rng(3)
    tq = np.sort(rng.uniform(0, s.horizon, 200))
    eq = [e0 + float(v) for v in tq]
    ref = np.asarray(prop.states_ecef(eq))
    r, v = traj.state_at(0, tq)
    assert np.abs(r - ref[:, :3]).max() < 0.05  # m
    assert np.abs(v - ref[:, 3:]).max() < 2e-3  # m/s
    rot = np.asarray(bh.rotation_eci_to_ecef(eq))
    vec = rng.normal(size=(tq.size, 3))
    vec /= np.linalg.norm(vec, axis=1, keepdims=True)
    want = np.einsum("tji,tj->ti", rot, vec)  # R^T: ECEF -> GCRF
    got = traj.ecef_to_eci(tq, vec)
    assert np.abs(got - want).max() < 1e-10


def test_grid_states_match_brahe_ecef(nominal_2h):
    s, x0, prop = nominal_2h
    t = time_grid(s.horizon, s.grid_step)[::37]
    e0 = epoch_of(s.orbit.epoch)
    traj = propagate(s, x0[None], workers=1, progress=False)
    ref = np.asarray(prop.states_ecef([e0 + float(v) for v in t]))
    assert np.abs(traj.r[0, ::37] - ref[:, :3]).max() < 1e-6
    assert np.abs(traj.v[0, ::37] - ref[:, 3:]).max() < 2e-3


def test_sampling_is_deterministic_and_streams_independent():
    s = scenario()
    plan, ev, _ = scenario_streams(s.seed)
    a = sample_initial_states(s, 50, plan)
    b = sample_initial_states(s, 50, scenario_streams(s.seed)[0])
    c = sample_initial_states(s, 50, ev)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)
    # RTN sds as configured: total 1000 m -> 577 m a radial axis
    dev = sample_deviations(s.uncertainty, initial_state(s), 4000, plan)
    rtn = dev[:, :3] @ rtn_basis(initial_state(s)).T
    assert rtn.std(axis=0) == pytest.approx([577.35] * 3, rel=0.05)
    assert np.all(dev[:, 3:] == 0)


def test_propagation_is_deterministic_across_worker_counts():
    s = scenario(horizon=1800.0)
    x = sample_initial_states(s, 3, scenario_streams(0)[0])
    one = propagate(s, x, workers=1, progress=False)
    two = propagate(s, x, workers=2, progress=False)
    assert np.array_equal(one.r, two.r) and np.array_equal(one.v, two.v)


def test_dask_path_matches_local():
    from distributed import Client, LocalCluster

    s = scenario(horizon=900.0)
    x = sample_initial_states(s, 2, scenario_streams(0)[0])
    local = propagate(s, x, workers=1, progress=False)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster, \
            Client(cluster) as client:
        remote = propagate(s, x, scheduler=client, progress=False)
    assert np.array_equal(local.r, remote.r)


def test_tle_orbit_is_propagated_to_the_epoch():
    bh = brahe()
    e = bh.Epoch.from_datetime(2024, 5, 31, 12, 0, 0.0, 0.0,
                               bh.TimeSystem.UTC)
    l1, l2 = bh.create_tle_lines(e, 97.5, 10.0, 0.001, 90.0, 0.0, 15.2,
                                 "12345", 0, 999, 100, "U", "24001A", 0.0,
                                 0.0, 0.0)
    s = parse_scenario({"horizon": 600.0, "orbit": {
        "epoch": "2024-06-01T00:00:00Z", "tle": [l1, l2]}})
    x0 = initial_state(s)
    ref = bh.SGPPropagator.from_tle(l1, l2, 60.0).state_gcrf(
        epoch_of(s.orbit.epoch))
    assert np.allclose(x0, ref)
    assert 6.8e6 < np.linalg.norm(x0[:3]) < 7.0e6


def _linear_vs_nonlinear(sigma, horizon, n):
    s = scenario(horizon=horizon, uncertainty={
        "position_sigma": sigma, "sigma_split": "total"})
    x0 = initial_state(s)
    dev = sample_deviations(s.uncertainty, x0, n, scenario_streams(1)[0])
    nl = propagate(s, x0 + dev, workers=2, progress=False)
    li = linear_ensemble(s, x0, dev)
    along = nl.v / np.linalg.norm(nl.v, axis=-1, keepdims=True)
    timing = np.abs(((li.r - nl.r) * along).sum(-1)) / np.linalg.norm(
        nl.v, axis=-1)
    pos = np.linalg.norm(li.r - nl.r, axis=-1)
    return pos, timing, np.linalg.norm(li.v - nl.v, axis=-1)


@pytest.mark.parametrize(("sigma", "max_timing"), [(100.0, 0.01),
                                                    (1000.0, 0.05)])
def test_linear_ensemble_agrees_with_nonlinear(sigma, max_timing):
    """6 h at the STM's own degree (20x20): along-track timing error of the
    curvilinear linear map, max over samples and time."""
    _pos, timing, vel = _linear_vs_nonlinear(sigma, 21600.0, 3)
    assert timing.max() < max_timing
    assert vel.max() < 0.5


@pytest.mark.slow
@pytest.mark.parametrize("sigma", [100.0, 1000.0, 5000.0])
def test_linear_ensemble_24h_report(sigma):
    pos, timing, _ = _linear_vs_nonlinear(sigma, 86400.0, 16)
    print(f"sigma {sigma:g} m: pos err median/max "
          f"{np.median(pos.max(1)):.1f}/{pos.max():.1f} m, timing err "
          f"median/max {np.median(timing.max(1)):.4f}/{timing.max():.4f} s")
    assert timing.max() < 0.01 * sigma


@pytest.mark.slow
def test_dask_scheduler_address_with_worker_processes():
    """The CLI path: a scheduler address and separate worker processes."""
    from distributed import LocalCluster

    s = scenario(horizon=900.0)
    x = sample_initial_states(s, 3, scenario_streams(0)[0])
    local = propagate(s, x, workers=1, progress=False)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        remote = propagate(s, x, scheduler=cluster.scheduler_address,
                           progress=False)
    assert np.array_equal(local.r, remote.r)
    assert np.array_equal(local.v, remote.v)
