"""Visibility windows: geometry, prefilter, edges, sub-step windows, brahe."""

from __future__ import annotations

import doctest
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import tasking_opt.engine.access
from tasking_opt.engine.access import (
    WindowSet,
    find_windows,
    geodetic_up,
    ground_points_ecef,
    visibility_cone,
    visibility_margin,
)
from tasking_opt.engine.orbit.trajectory import OMEGA_EARTH, Trajectories

GM = 3.986004418e14
EPOCH = "2024-06-01T00:00:00Z"


def circular_orbit(
    altitude: float,
    inclination: float,
    duration: float,
    step: float,
    raan: float = 0.0,
    phases: tuple[float, ...] = (0.0,),
) -> Trajectories:
    """Closed-form two-body circular orbits seen from a uniformly spinning
    Earth (ECI = ECEF at t = 0): exact states at any step."""
    t = np.arange(0.0, duration + step / 2, step)
    a = 6378137.0 + altitude
    n = math.sqrt(GM / a**3)
    inc, om = math.radians(inclination), math.radians(raan)
    p = np.array([math.cos(om), math.sin(om), 0.0])
    q = np.array(
        [-math.sin(om) * math.cos(inc), math.cos(om) * math.cos(inc),
         math.sin(inc)]
    )
    th = OMEGA_EARTH * t
    rot = np.zeros((t.size, 3, 3))
    rot[:, 0, 0] = rot[:, 1, 1] = np.cos(th)
    rot[:, 0, 1], rot[:, 1, 0] = np.sin(th), -np.sin(th)
    rot[:, 2, 2] = 1.0
    rs, vs = [], []
    for ph in phases:
        u = n * t + ph
        r_eci = a * (np.cos(u)[:, None] * p + np.sin(u)[:, None] * q)
        v_eci = a * n * (-np.sin(u)[:, None] * p + np.cos(u)[:, None] * q)
        r = np.einsum("tij,tj->ti", rot, r_eci)
        v = np.einsum("tij,tj->ti", rot, v_eci)
        v -= np.cross([0.0, 0.0, OMEGA_EARTH], r)
        rs.append(r)
        vs.append(v)
    return Trajectories(t, np.array(rs), np.array(vs), rot, EPOCH)


def random_points(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    lat = np.degrees(np.arcsin(rng.uniform(-1.0, 1.0, n)))
    return lat, rng.uniform(-180.0, 180.0, n)


def by_target(w: WindowSet) -> tuple[np.ndarray, ...]:
    order = np.lexsort((w.start, w.target))
    return w.target[order], w.start[order], w.end[order]


@pytest.fixture(scope="module")
def six_hours() -> Trajectories:
    """550 km, 97.6 deg circular orbit, 6 h on a 10 s grid."""
    return circular_orbit(550e3, 97.6, 6 * 3600.0, 10.0)


def test_doctests():
    assert doctest.testmod(tasking_opt.engine.access).failed == 0


def test_ground_points_match_brahe():
    from tasking_opt.engine.orbit.frames import brahe

    bh = brahe()
    lat, lon = random_points(20, 3)
    alt = np.linspace(-100.0, 5000.0, 20)
    ours = ground_points_ecef(lat, lon, alt)
    for i in range(20):
        ref = bh.position_geodetic_to_ecef(
            [lon[i], lat[i], alt[i]], bh.AngleFormat.DEGREES
        )
        np.testing.assert_allclose(ours[i], ref, atol=1e-6)
    up = geodetic_up(lat, lon)
    np.testing.assert_allclose(np.linalg.norm(up, axis=1), 1.0)


def test_cone_bounds_every_visible_target():
    rng = np.random.default_rng(5)
    lat, lon = random_points(20000, 6)
    p = ground_points_ecef(lat, lon, rng.uniform(0.0, 3000.0, lat.size))
    up = geodetic_up(lat, lon)
    limits = ((50.0, 0.0), (30.0, 0.0), (89.0, 5.0), (120.0, -5.0))
    for max_on, min_el in limits:
        r_sat = 6378137.0 + rng.uniform(400e3, 800e3)
        sat = np.array([r_sat, 0.0, 0.0])
        vis = visibility_margin(sat, p, up, max_on, min_el) >= 0
        angle = np.arccos(p[:, 0] / np.linalg.norm(p, axis=1))
        cone = visibility_cone(
            max_on, min_el, r_sat, float(np.linalg.norm(p, axis=1).min())
        )
        assert vis.any()
        assert angle[vis].max() <= cone
        # and the bound is tight to within a degree
        assert cone - angle[vis].max() < math.radians(1.0)


def test_prefilter_misses_nothing(six_hours):
    """Every visible (target, epoch) of a brute-force check of every target
    at every step lies in a returned window, and no window holds an
    invisible epoch."""
    lat, lon = random_points(400, 1)
    ws = find_windows(six_hours, lat, lon, max_off_nadir=50.0)[0]
    p, up = ground_points_ecef(lat, lon), geodetic_up(lat, lon)
    g = visibility_margin(six_hours.r[0][:, None], p, up, 50.0, 0.0)
    t = six_hours.t
    inside = np.zeros_like(g, dtype=bool)
    for j, a, b in zip(ws.target, ws.start, ws.end, strict=True):
        inside[(t >= a) & (t <= b), j] = True
    assert len(ws) > 50
    np.testing.assert_array_equal(inside, g >= 0)


def test_edges_are_refined_to_tol(six_hours):
    lat, lon = random_points(300, 2)
    tol = 0.01
    ws = find_windows(six_hours, lat, lon, max_off_nadir=50.0, tol=tol)[0]
    p, up = ground_points_ecef(lat, lon), geodetic_up(lat, lon)

    inner = ~ws.clipped_start & ~ws.clipped_end
    j = ws.target[inner]

    def margin(times):
        pos, _ = six_hours.state_at(0, times)
        return visibility_margin(pos, p[j], up[j], 50.0, 0.0)

    start, end = ws.start[inner], ws.end[inner]
    assert inner.sum() > 50
    assert (margin(start) >= 0).all()
    assert (margin(end) >= 0).all()
    assert (margin(start - tol) < 0).all()
    assert (margin(end + tol) < 0).all()
    assert (np.diff(ws.start) >= 0).all()
    assert ws.target.dtype == np.int32


def test_short_windows_between_grid_epochs():
    """On a 60 s grid the same windows appear as on a 2 s grid, including
    those shorter than a step that no grid epoch sees."""
    lat, lon = random_points(1500, 4)
    fine = find_windows(
        circular_orbit(550e3, 97.6, 4 * 3600.0, 2.0), lat, lon,
        max_off_nadir=50.0, tol=1e-3,
    )[0]
    coarse = find_windows(
        circular_orbit(550e3, 97.6, 4 * 3600.0, 60.0), lat, lon,
        max_off_nadir=50.0, tol=1e-3,
    )[0]
    assert (fine.duration < 60.0).sum() >= 10
    ft, fs, fe = by_target(fine)
    ct, cs, ce = by_target(coarse)
    np.testing.assert_array_equal(ct, ft)
    # Hermite interpolation on a 60 s grid is good to a few ms here
    np.testing.assert_allclose(cs, fs, atol=0.01)
    np.testing.assert_allclose(ce, fe, atol=0.01)


def test_windows_clipped_to_grid():
    traj = circular_orbit(550e3, 97.6, 600.0, 10.0)
    # a target right under the satellite at t = 0, and one under it at the
    # end of the grid
    sub = traj.r[0][[0, -1]]
    lat = np.degrees(np.arcsin(sub[:, 2] / np.linalg.norm(sub, axis=1)))
    lon = np.degrees(np.arctan2(sub[:, 1], sub[:, 0]))
    ws = find_windows(traj, lat, lon, max_off_nadir=50.0)[0]
    first, last = ws.target == 0, ws.target == 1
    assert ws.clipped_start[first].all() and ws.start[first][0] == 0.0
    assert not ws.clipped_end[first].any()
    assert ws.clipped_end[last].all() and ws.end[last][-1] == 600.0
    windows = ws.to_windows()
    assert len(windows) == len(ws)


def test_one_window_set_per_trajectory():
    traj = circular_orbit(
        550e3, 97.6, 3600.0, 10.0, phases=(0.0, 0.001, 0.002)
    )
    lat, lon = random_points(500, 7)
    ws = find_windows(traj, lat, lon, max_off_nadir=50.0)
    assert len(ws) == 3
    sub = find_windows(traj, lat, lon, max_off_nadir=50.0, trajectories=[2])
    np.testing.assert_array_equal(sub[0].start, ws[2].start)
    # a 0.001 rad phase lead is ~0.96 s earlier along track
    t0, s0, _ = by_target(ws[0])
    t1, s1, _ = by_target(ws[1])
    inner = ~np.isin(t0, ws[0].target[ws[0].clipped_start])
    assert np.array_equal(t0, t1)
    shift = s0[inner] - s1[inner]
    assert np.median(shift) == pytest.approx(0.001 / 1.1e-3, abs=0.2)


def test_no_targets_and_bad_arguments(six_hours):
    assert len(find_windows(six_hours, [], [], max_off_nadir=50.0)[0]) == 0
    # a short arc passing 6.6 deg from a target: inside the prefilter cone
    # (candidate pairs) but beyond the 6.4 deg visibility limit
    arc = circular_orbit(550e3, 97.6, 60.0, 10.0)
    ws = find_windows(arc, [0.0, 60.0], [6.6, 0.0], max_off_nadir=50.0)
    assert len(ws[0]) == 0
    with pytest.raises(ValueError):
        find_windows(six_hours, [0.0], [0.0], max_off_nadir=0.0)
    with pytest.raises(ValueError):
        find_windows(six_hours, [0.0], [0.0], max_off_nadir=50.0, tol=0.0)
    with pytest.raises(ValueError):
        find_windows(six_hours, [0.0, 1.0], [0.0], max_off_nadir=50.0)


def test_matches_brahe_location_accesses():
    """Our windows against brahe's own access search (OffNadir AND
    Elevation) on the same Keplerian orbit: same windows, edges within
    10 ms."""
    from tasking_opt.engine.orbit.frames import brahe, epoch_of, grid_rotations

    bh = brahe()
    epoch = epoch_of(EPOCH)
    oe = np.array([bh.R_EARTH + 550e3, 0.001, 97.6, 30.0, 0.0, 10.0])
    prop = bh.KeplerianPropagator.from_keplerian(
        epoch, oe, bh.AngleFormat.DEGREES, 10.0
    )
    horizon = 3 * 3600.0
    prop.propagate_to(epoch + horizon)
    t = np.arange(0.0, horizon + 1.0, 10.0)
    x = np.asarray(prop.states_eci([epoch + float(s) for s in t]))
    rot = grid_rotations(EPOCH, t)
    r = np.einsum("tij,tj->ti", rot, x[:, :3])
    v = np.einsum("tij,tj->ti", rot, x[:, 3:])
    v -= np.cross([0.0, 0.0, OMEGA_EARTH], r)
    traj = Trajectories(t, r, v, rot, EPOCH)

    # targets scattered around the ground track so that most have a window
    rng = np.random.default_rng(8)
    k = rng.choice(t.size, 80, replace=False)
    sub = r[k] / np.linalg.norm(r[k], axis=1)[:, None]
    lat = np.degrees(np.arcsin(sub[:, 2])) + rng.uniform(-6, 6, 80)
    lat = np.clip(lat, -89.0, 89.0)
    lon = np.degrees(np.arctan2(sub[:, 1], sub[:, 0])) + rng.uniform(-6, 6, 80)
    lon = (lon + 180.0) % 360.0 - 180.0
    ours = find_windows(traj, lat, lon, max_off_nadir=45.0, tol=1e-3)[0]

    locs = [
        bh.PointLocation(float(lo), float(la), 0.0).with_id(i)
        for i, (lo, la) in enumerate(zip(lon, lat, strict=True))
    ]
    con = bh.ConstraintAll([
        bh.OffNadirConstraint(max_off_nadir_deg=45.0),
        bh.ElevationConstraint(min_elevation_deg=0.0),
    ])
    cfg = bh.AccessSearchConfig(initial_time_step=5.0, time_tolerance=1e-4)
    wins = bh.location_accesses(
        locs, prop.trajectory.to_ecef(), epoch, epoch + horizon, con,
        config=cfg,
    )
    bt = np.array([w.location_id for w in wins])
    bs = np.array([w.start - epoch for w in wins])
    be = np.array([w.end - epoch for w in wins])
    order = np.lexsort((bs, bt))
    ot, os_, oe_ = by_target(ours)
    assert len(ours) > 40
    np.testing.assert_array_equal(ot, bt[order])
    np.testing.assert_allclose(os_, bs[order], atol=0.01)
    np.testing.assert_allclose(oe_, be[order], atol=0.01)


@settings(max_examples=6, deadline=None)
@given(
    max_on=st.floats(15.0, 65.0),
    step=st.sampled_from([20.0, 45.0, 90.0]),
    seed=st.integers(0, 2**16),
)
def test_coarse_grid_finds_the_fine_grid_windows(max_on, step, seed):
    """Property: whatever the off-nadir limit and grid step, a coarse grid
    gives the windows of a 1 s grid (edges to the interpolation error)."""
    lat, lon = random_points(300, seed)
    kw = dict(max_off_nadir=max_on, tol=1e-3)
    fine = find_windows(
        circular_orbit(550e3, 97.6, 7200.0, 1.0), lat, lon, **kw
    )[0]
    coarse = find_windows(
        circular_orbit(550e3, 97.6, 7200.0, step), lat, lon, **kw
    )[0]
    # a window shorter than the interpolation error may legitimately vanish
    assume((fine.duration > 0.5).all())
    ft, fs, fe = by_target(fine)
    ct, cs, ce = by_target(coarse)
    np.testing.assert_array_equal(ct, ft)
    np.testing.assert_allclose(cs, fs, atol=0.02)
    np.testing.assert_allclose(ce, fe, atol=0.02)


def test_short_window_in_the_last_grid_step_is_found():
    """Regression (found by the property above): a 14.5 s window between
    the last two epochs of a 90 s grid has no epoch after it to make its
    margin a local maximum; it must still be found."""
    lat, lon = random_points(300, 0)
    kw = dict(max_off_nadir=17.0, tol=1e-3)
    fine = find_windows(
        circular_orbit(550e3, 97.6, 7200.0, 1.0), lat, lon, **kw)[0]
    coarse = find_windows(
        circular_orbit(550e3, 97.6, 7200.0, 90.0), lat, lon, **kw)[0]
    i = int(np.flatnonzero(fine.target == 26)[0])
    assert fine.start[i] > 7110.0 and fine.duration[i] < 20.0
    ft, fs, fe = by_target(fine)
    ct, cs, ce = by_target(coarse)
    np.testing.assert_array_equal(ct, ft)
    np.testing.assert_allclose(cs, fs, atol=0.02)
    np.testing.assert_allclose(ce, fe, atol=0.02)
