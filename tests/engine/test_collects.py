"""Collects: discretisation, line of sight, feasibility vs brute force."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.access import WindowSet, find_windows
from tasking_opt.engine.agility import (
    build_transitions,
    certified_horizon,
    physical_may_follow,
)
from tasking_opt.engine.collects import (
    collect_times,
    feasibility,
    make_collects,
    off_nadir_angle,
    target_points,
)
from tasking_opt.engine.orbit.initial import initial_state
from tasking_opt.engine.orbit.propagate import propagate
from tasking_opt.engine.scenario import default_scenario_path, load_scenario
from tasking_opt.instance import Collects, Windows
from tasking_opt.transitions import SlewModel


def _window_set(rng, num_targets, horizon, per_target):
    """Random non-overlapping windows per target."""
    tt, ss, ee = [], [], []
    for j in range(num_targets):
        k = rng.integers(0, per_target + 1)
        edges = np.sort(rng.uniform(0, horizon, 2 * k))
        tt += [j] * k
        ss += list(edges[0::2])
        ee += list(edges[1::2])
    tt, ss, ee = map(np.asarray, (tt, ss, ee))
    order = np.lexsort((tt, ss))
    z = np.zeros(len(tt), bool)
    return WindowSet(tt[order].astype(np.int32), ss[order].astype(float),
                     ee[order].astype(float), z, z)


def test_feasibility_matches_brute_force():
    rng = np.random.default_rng(5)
    nt, horizon = 30, 2000.0
    sets = [_window_set(rng, nt, horizon, 4) for _ in range(6)]
    n = 3000
    start = np.sort(rng.uniform(0, horizon - 3, n))
    # some collects exactly at window edges of scenario 0
    edge = rng.choice(len(sets[0]), 20)
    target = rng.integers(0, nt, n)
    start[:20], target[:20] = sets[0].start[edge], sets[0].target[edge]
    order = np.argsort(start, kind="stable")
    start, target = start[order], target[order]
    dur = 3.0
    los = np.tile([0.0, 0.0, 1.0], (n, 1))
    c = Collects(target, np.arange(n), start, start + dur, los, los)
    got = feasibility(c, sets)
    want = np.zeros_like(got)
    for s, ws in enumerate(sets):
        for i in range(n):
            m = (ws.target == c.target[i]) & (ws.start <= c.start[i]) & (
                c.end[i] <= ws.end)
            want[i, s] = m.any()
    assert np.array_equal(got, want)
    assert want.any() and not want.all()


def test_collect_times_fill_each_window():
    w = Windows([0, 1, 2], [0.0, 100.0, 200.0], [183.0, 103.0, 202.0])
    idx, start = collect_times(w, 3.0, 10.0)
    assert idx.tolist() == [0] * 19 + [1]
    assert start[-1] == 100.0 and start[18] == 180.0


@pytest.fixture(scope="module")
def nominal_case():
    """Default scenario, 1 h: nominal trajectory and windows of 300
    random targets."""
    from tasking_opt.engine.generate import random_targets

    s = load_scenario(default_scenario_path(), horizon=3600.0)
    tg = random_targets(300, 1)
    traj = propagate(s, initial_state(s)[None], workers=1, progress=False)
    ws = find_windows(traj, tg.lat, tg.lon, tg.alt,
                      max_off_nadir=s.sensor.max_off_nadir)
    return s, tg, traj, ws[0]


def test_collects_lie_in_nominal_windows_and_see_the_target(nominal_case):
    s, tg, traj, ws = nominal_case
    w = ws.to_windows()
    c = make_collects(w, traj, tg.lat, tg.lon, tg.alt,
                      duration=3.0, step=10.0)
    assert len(c) > 50
    assert np.all(c.start >= w.start[c.window])
    assert np.all(c.end <= w.end[c.window] + 1e-9)
    # every collect is feasible in the trajectory that made it
    assert feasibility(c, [ws]).all()
    # line of sight within the off-nadir cone about the inertial nadir
    for times, los in ((c.start, c.los_start), (c.end, c.los_end)):
        r, _ = traj.state_at(0, times)
        nadir = traj.ecef_to_eci(times, -r / np.linalg.norm(
            r, axis=1, keepdims=True))
        ang = np.degrees(np.arccos(np.clip((los * nadir).sum(1), -1, 1)))
        assert ang.max() <= s.sensor.max_off_nadir + 1e-3
    # the line of sight turns slower than the slew rate within a collect
    turn = np.degrees(np.arccos(np.clip(
        (c.los_start * c.los_end).sum(1), -1, 1))) / 3.0
    assert turn.max() < s.sensor.slew_rate


def test_off_nadir_angle_matches_inertial_computation(nominal_case):
    _, tg, traj, ws = nominal_case
    c = make_collects(ws.to_windows(), traj, tg.lat, tg.lon, tg.alt,
                      duration=3.0, step=10.0)
    pts = target_points(c.target, tg.lat, tg.lon, tg.alt)
    got = off_nadir_angle(traj, 0, c.end, pts)
    r, _ = traj.state_at(0, c.end)
    nadir = traj.ecef_to_eci(c.end, -r / np.linalg.norm(r, axis=1,
                                                        keepdims=True))
    want = np.degrees(np.arccos(np.clip((c.los_end * nadir).sum(1), -1, 1)))
    assert np.allclose(got, want, atol=1e-6)


def test_nadir_rate_is_the_orbital_rate(nominal_case):
    _, _, traj, _ = nominal_case
    rate = traj.nadir_rate(0)
    # 550 km circular: 360 deg per ~95.6 min
    assert 0.0625 < rate < 0.0630
    # and it bounds the turn of the inertial nadir between grid nodes
    t = np.linspace(traj.t[0], traj.t[-1], 2001)
    r, _ = traj.state_at(0, t)
    n = traj.ecef_to_eci(t, -r / np.linalg.norm(r, axis=1, keepdims=True))
    turn = np.degrees(np.arccos(np.clip((n[1:] * n[:-1]).sum(1), -1, 1)))
    assert (turn / np.diff(t)).max() <= rate * 1.001


def test_certified_horizon_keeps_the_relation_exact(nominal_case):
    """Every pair beyond the certified horizon is physically possible, and
    the structure built with it is the same relation as the angle-free one,
    with fewer entries."""
    s, tg, traj, ws = nominal_case
    c = make_collects(ws.to_windows(), traj, tg.lat, tg.lon, tg.alt,
                      duration=3.0, step=10.0)
    slew = SlewModel(s.sensor.slew_rate, s.sensor.settle_time)
    pts = target_points(c.target, tg.lat, tg.lon, tg.alt)
    h = certified_horizon(slew, off_nadir_angle(traj, 0, c.end, pts),
                          float(off_nadir_angle(traj, 0, c.start, pts).max()),
                          traj.nadir_rate(0))
    assert h.max() < 0.7 * slew.horizon
    gap = c.start[None, :] - c.end[:, None]
    beyond = gap >= h[:, None]
    ok = physical_may_follow(slew, c.end[:, None], c.los_end[:, None, :],
                             c.start[None, :], c.los_start[None, :, :])
    assert beyond.any() and ok[beyond].all()
    args = (c.window, c.start, c.end, c.los_start, c.los_end, slew)
    plain, d0 = build_transitions(*args)
    tight, d1 = build_transitions(*args, horizon=h)
    n = len(c)
    a, b = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    assert (d0, d1) == (0, 0)
    assert np.array_equal(plain.may_follow(a, b), tight.may_follow(a, b))
    assert np.array_equal(tight.may_follow(a, b), ok)
    assert tight.num_entries < plain.num_entries
