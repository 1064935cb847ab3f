"""generate(): determinism, consistency, linear against nonlinear windows."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.access import find_windows
from tasking_opt.engine.collects import feasibility
from tasking_opt.engine.generate import (
    generate,
    instance_from_trajectories,
    trajectories,
)
from tasking_opt.engine.scenario import default_scenario_path, load_scenario
from tasking_opt.io import read_evaluation, read_instance, write

SMALL = {"horizon": 3600.0, "planning_scenarios": 3,
         "evaluation_scenarios": 4,
         "targets": {"source": "random", "count": 300}}


def small(**over):
    """Default scenario cut to 1 h, 300 random targets, K=3, M=4."""
    return load_scenario(default_scenario_path(), **{**SMALL, **over})


@pytest.fixture(scope="module")
def made():
    s = small()
    return s, *generate(s, progress=False, workers=1)


def test_generate_is_byte_identical_twice(made, tmp_path):
    s, inst, ev = made
    inst2, ev2 = generate(s, progress=False, workers=2)
    paths = []
    for i, (a, b) in enumerate(((inst, ev), (inst2, ev2))):
        pa, pb = tmp_path / f"i{i}.npz", tmp_path / f"e{i}.npz"
        write(a, pa), write(b, pb)
        paths.append((pa.read_bytes(), pb.read_bytes()))
    assert paths[0] == paths[1]
    assert read_instance(tmp_path / "i0.npz") == inst
    assert read_evaluation(tmp_path / "e0.npz") == ev


def test_instance_is_consistent_with_its_trajectories(made):
    s, inst, ev = made
    assert inst.num_scenarios == 3 and ev.num_scenarios == 4
    assert inst.num_collects > 50
    assert inst.meta.seed == s.seed
    assert inst.meta.scenario["ensemble"] == "nonlinear"
    assert inst.meta.epoch == "2024-06-01T00:00:00Z"
    traj = trajectories(s, progress=False, workers=1)
    ws = find_windows(traj, inst.targets.lat, inst.targets.lon,
                      inst.targets.alt, max_off_nadir=s.sensor.max_off_nadir,
                      tol=0.01)
    feas = feasibility(inst.collects, ws)
    again, ev_again = instance_from_trajectories(s, traj, inst.targets,
                                                 progress=False)
    assert again == inst and ev_again == ev
    assert feas[:, 0].all()  # nominal
    assert np.array_equal(feas[:, 1:4], inst.feasible)
    assert np.array_equal(feas[:, 4:], ev.feasible)


def test_seed_changes_scenarios(made):
    s, inst, _ = made
    other, _ = generate(s.replace(seed=1), progress=False, workers=1)
    assert other.targets != inst.targets


def test_linear_generate_runs_and_agrees(made):
    s, inst, _ev = made
    lin, _lev = generate(s, linear=True, progress=False)
    assert lin.collects == inst.collects  # same nominal
    # 1000 m over 1 h: linear and nonlinear feasibility nearly identical
    assert (lin.feasible != inst.feasible).mean() < 0.01
    assert lin.meta.scenario["ensemble"] == "linear"


def _matched_starts(ws, ref):
    """Start time of the window of ``ws`` matching each window of ``ref``
    (same target, nearest start; NaN if none within 120 s)."""
    out = np.full(len(ref), np.nan)
    for j in np.unique(ref.target):
        mine = ws.start[ws.target == j]
        if mine.size == 0:
            continue
        sel = np.flatnonzero(ref.target == j)
        d = np.abs(mine[None, :] - ref.start[sel, None])
        best = d.argmin(1)
        ok = d[np.arange(sel.size), best] < 120.0
        out[sel[ok]] = mine[best[ok]]
    return out


def window_start_errors(sigma, horizon, num, targets=300, degree=20):
    """Linear minus nonlinear window start times (s), matched windows of
    ``num`` sampled trajectories, and the nonlinear start-time spread.
    The nominal uses gravity ``degree``; the STM always 20x20."""
    from tasking_opt.engine.generate import random_targets

    s = small(horizon=horizon, planning_scenarios=num,
              evaluation_scenarios=1,
              uncertainty={"position_sigma": sigma, "sigma_split": "total"},
              force_model={"gravity_degree": degree, "gravity_order": degree,
                           "stm_gravity_degree": 20})
    tg = random_targets(targets, 2)
    kw = dict(max_off_nadir=s.sensor.max_off_nadir, tol=0.01)
    nl = find_windows(trajectories(s, progress=False), tg.lat, tg.lon,
                      tg.alt, **kw)
    li = find_windows(trajectories(s, linear=True, progress=False), tg.lat,
                      tg.lon, tg.alt, **kw)
    ref = nl[0]
    a = np.array([_matched_starts(w, ref) for w in nl[1:num + 1]])
    b = np.array([_matched_starts(w, ref) for w in li[1:num + 1]])
    both = np.isfinite(a) & np.isfinite(b)
    clipped = ref.clipped_start[None, :] | ref.clipped_end[None, :]
    both &= ~np.broadcast_to(clipped, both.shape)
    spread = np.nanstd(a - ref.start[None, :], axis=0)
    return (b - a)[both], spread


def test_linear_window_starts_agree_short():
    """1000 m, 3 h: linear and nonlinear window starts within 0.05 s."""
    err, _spread = window_start_errors(1000.0, 10800.0, 4)
    assert err.size > 20
    assert np.abs(err).max() < 0.05


@pytest.mark.slow
@pytest.mark.parametrize(("sigma", "degree"), [
    (100.0, 20), (1000.0, 20), (5000.0, 20), (1000.0, 120)])
def test_linear_window_starts_24h_report(sigma, degree):
    err, spread = window_start_errors(sigma, 86400.0, 12, targets=600,
                                      degree=degree)
    print(f"\nsigma {sigma:g} m, nominal {degree}x{degree}, STM 20x20, "
          f"24 h, 12 trajectories, {err.size} matched "
          f"windows: |linear - nonlinear| start median "
          f"{np.median(np.abs(err)):.4f} s, 95 % "
          f"{np.quantile(np.abs(err), 0.95):.4f} s, max "
          f"{np.abs(err).max():.4f} s; nonlinear start sd median "
          f"{np.nanmedian(spread):.2f} s")
    assert np.quantile(np.abs(err), 0.95) < 0.01 * sigma


def test_the_instance_holds_the_nominal_ephemeris(made):
    """Exports read the nominal orbit from the instance: the stored
    samples are the nominal trajectory's, and between them the
    interpolation follows it to metres."""
    s, inst, _ = made
    traj = trajectories(s, progress=False, workers=1)
    eph = inst.ephemeris
    assert eph is not None and eph.t[0] == 0.0 and eph.t[-1] == traj.t[-1]
    assert np.diff(eph.t).max() <= 60.0 + 1e-9
    on_grid = np.isin(traj.t, eph.t)
    np.testing.assert_array_equal(eph.position, traj.r[0, on_grid])
    between = ~on_grid
    err = np.linalg.norm(eph.position_at(0, traj.t[between])
                         - traj.r[0, between], axis=1)
    assert err.max() < 10.0
