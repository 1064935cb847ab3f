"""Synthetic instances without an orbit: for tests, examples and solver work.

:func:`random_instance` mimics what the orbit engine produces: windows of a
few minutes spread over the horizon, collects stepped through each window,
line-of-sight vectors that turn slower than the slew rate (so the compact
transition structure is exact), and scenarios in which every window is
shifted by one along-track timing error per scenario that grows with time
since epoch, as an orbit error does. :func:`random_fleet_instance` does the
same for several satellites over one target list (one independent orbit
error per satellite and scenario). :func:`chain_instance` is the smallest
instance with an obvious optimum.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .._version import __version__
from ..instance import (
    Collects,
    EvaluationSet,
    Instance,
    Metadata,
    Targets,
    Windows,
)
from ..transitions import SlewModel, ranges
from .agility import build_transitions
from .fleet import combine, combine_evaluations

__all__ = ["chain_instance", "random_fleet_instance", "random_instance"]

_EPOCH = "2024-06-01T00:00:00Z"


def _rotate(v: NDArray, axis: NDArray, angle: NDArray) -> NDArray:
    """Rodrigues rotation of vectors ``v`` about unit ``axis`` (rows)."""
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    return (
        v * c
        + np.cross(axis, v) * s
        + axis * (np.einsum("ij,ij->i", axis, v)[:, None]) * (1 - c)
    )


def _unit(v: NDArray) -> NDArray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def chain_instance(
    n: int, gap: float = 10.0, duration: float = 3.0, p: float = 1.0
) -> Instance:
    """``n`` targets with one collect each, ``gap`` s apart, all compatible.

    Every collect may follow every earlier one; each is feasible in a share
    ``p`` of 10 planning scenarios (rounded down).
    """
    start = np.arange(n, dtype=float) * gap
    end = start + duration
    los = np.tile([0.0, 0.0, -1.0], (n, 1))
    slew = SlewModel(rate=1.0, settle=1.0)
    trans, _ = build_transitions(np.arange(n), start, end, los, los, slew, n)
    k = 10
    feas = np.zeros((n, k), dtype=bool)
    feas[:, : int(np.floor(p * k + 1e-9))] = True
    return Instance(
        Targets(
            tuple(f"T{i}" for i in range(n)),
            np.zeros(n), np.linspace(-170, 170, n), np.zeros(n), np.ones(n),
        ),
        Windows(np.arange(n), start, end),
        Collects(np.arange(n), np.arange(n), start, end, los, los),
        slew,
        trans,
        feas,
        Metadata(name=f"chain-{n}", epoch=_EPOCH,
                 horizon=float(end[-1] + gap) if n else gap),
    )


def random_instance(
    num_targets: int = 40,
    *,
    horizon: float = 6 * 3600.0,
    seed: int = 0,
    windows_per_target: float = 1.5,
    window_duration: tuple[float, float] = (60.0, 200.0),
    collect_duration: float = 3.0,
    collect_step: float = 10.0,
    slew_rate: float = 1.0,
    settle: float = 2.0,
    max_off_nadir: float = 50.0,
    timing_sigma: tuple[float, float] = (1.0, 20.0),
    num_scenarios: int = 10,
    num_evaluation: int = 100,
    reward: str = "unit",
    satellites: int = 1,
) -> tuple[Instance, EvaluationSet]:
    """A random instance and its evaluation set, shaped like a real day.

    Parameters
    ----------
    num_targets
        Number of targets.
    horizon
        Planning horizon, s.
    seed
        Seed; the planning and evaluation scenarios use independent
        streams spawned from it.
    windows_per_target
        Mean number of windows per target (Poisson, at least one).
    window_duration
        Range of window durations, s.
    collect_duration, collect_step
        Collect length and spacing of collect starts within a window, s.
    slew_rate, settle
        Slew model, deg/s and s.
    max_off_nadir
        Cone half-angle of the line-of-sight about nadir, deg.
    timing_sigma
        Along-track timing error sd at the epoch and at the horizon, s.
    num_scenarios, num_evaluation
        Planning (K) and evaluation (M) scenarios.
    reward
        ``"unit"`` (all 1) or ``"random"`` (uniform 1..10 integers).
    satellites
        Number of satellites; more than one gives
        :func:`random_fleet_instance` (same agility for every satellite).

    Returns
    -------
    instance, evaluation
        The instance and its held-out scenarios.
    """
    if satellites != 1:
        return random_fleet_instance(
            num_targets, satellites, horizon=horizon, seed=seed,
            windows_per_target=windows_per_target,
            window_duration=window_duration,
            collect_duration=collect_duration, collect_step=collect_step,
            slew_rates=[slew_rate] * satellites,
            settle_times=[settle] * satellites,
            max_off_nadir=max_off_nadir, timing_sigma=timing_sigma,
            num_scenarios=num_scenarios, num_evaluation=num_evaluation,
            reward=reward)
    geo, plan_ss, eval_ss = np.random.SeedSequence(seed).spawn(3)
    rng = np.random.default_rng(geo)
    nt = int(num_targets)
    # the draws happen in this order: targets, windows, then geometry
    lat, lon, rew = _random_targets(rng, nt, reward)
    return _one_satellite(
        rng, (lat, lon, rew), plan_ss, eval_ss, horizon=horizon, seed=seed,
        windows_per_target=windows_per_target,
        window_duration=window_duration, collect_duration=collect_duration,
        collect_step=collect_step, slew=SlewModel(slew_rate, settle),
        max_off_nadir=max_off_nadir, timing_sigma=timing_sigma,
        num_scenarios=num_scenarios, num_evaluation=num_evaluation)


def _one_satellite(
    rng: np.random.Generator, targets: tuple[NDArray, NDArray, NDArray],
    plan_ss: np.random.SeedSequence, eval_ss: np.random.SeedSequence, *,
    horizon: float, seed: int, windows_per_target: float,
    window_duration: tuple[float, float], collect_duration: float,
    collect_step: float, slew: SlewModel, max_off_nadir: float,
    timing_sigma: tuple[float, float], num_scenarios: int,
    num_evaluation: int,
) -> tuple[Instance, EvaluationSet]:
    """Windows, collects and scenarios of one satellite over ``targets``
    (latitudes, longitudes, rewards), drawn from ``rng`` in this order:
    windows, then geometry."""
    lat, lon, rew = targets
    nt = lat.shape[0]
    slew_rate = slew.rate
    wt, ws, we = _random_windows(rng, nt, horizon, windows_per_target,
                                 window_duration)
    cw, cs, ce = _stepped_collects(ws, we, collect_duration, collect_step)
    ls, le = _line_of_sight(rng, ws, we, cw, cs, ce, max_off_nadir,
                            slew_rate)
    trans, dropped = build_transitions(cw, cs, ce, ls, le, slew, wt.size)
    if dropped:  # pragma: no cover - sweep < slew rate keeps this exact
        raise RuntimeError(f"synthetic geometry dropped {dropped} transitions")
    shifts = _Shifts(ws, we, cw, cs, ce, horizon, timing_sigma)
    scenario = {"kind": "synthetic", "num_targets": nt,
                "collect_duration": collect_duration,
                "collect_step": collect_step,
                "timing_sigma": list(timing_sigma)}
    inst = Instance(
        Targets(tuple(f"S{i:05d}" for i in range(nt)), lat, lon,
                np.zeros(nt), rew),
        Windows(wt, ws, we), Collects(wt[cw], cw, cs, ce, ls, le), slew,
        trans, shifts.feasible(plan_ss, num_scenarios),
        _metadata(nt, seed, horizon, scenario),
    )
    ev = EvaluationSet(inst.fingerprint,
                       shifts.feasible(eval_ss, num_evaluation),
                       _metadata(nt, seed, horizon, scenario))
    return inst, ev


def random_fleet_instance(
    num_targets: int = 40,
    num_satellites: int = 2,
    *,
    horizon: float = 6 * 3600.0,
    seed: int = 0,
    windows_per_target: float = 1.5,
    window_duration: tuple[float, float] = (60.0, 200.0),
    collect_duration: float = 3.0,
    collect_step: float = 10.0,
    slew_rates: Sequence[float] | None = None,
    settle_times: Sequence[float] | None = None,
    max_off_nadir: float = 50.0,
    timing_sigma: tuple[float, float] = (1.0, 20.0),
    num_scenarios: int = 10,
    num_evaluation: int = 100,
    reward: str = "unit",
) -> tuple[Instance, EvaluationSet]:
    """A random fleet instance and its evaluation set: ``num_satellites``
    satellites over one target list.

    Each satellite sees every target in its own random windows
    (``windows_per_target`` on average, at least one), so every target is
    visible to every satellite. Each scenario is one joint draw: every
    satellite gets its own timing error in it, independent of the others'.
    The parameters are those of :func:`random_instance`, per satellite.

    Parameters
    ----------
    num_targets, num_satellites
        Sizes.
    slew_rates, settle_times
        Agility of each satellite (default: 1 deg/s and 2 s for all).
    horizon, seed, windows_per_target, window_duration, collect_duration, collect_step, max_off_nadir, timing_sigma, num_scenarios, num_evaluation, reward
        As for :func:`random_instance`.

    Returns
    -------
    instance, evaluation
        The fleet instance (satellites ``"sat-0"``, ``"sat-1"``, ...) and
        its held-out scenarios; the same seed gives the same arrays.

    Examples
    --------
    >>> inst, ev = random_fleet_instance(6, 2, horizon=3600.0, seed=1,
    ...                                  slew_rates=[1.0, 2.0])
    >>> inst.satellites.name, inst.satellites.slew(1).rate
    (('sat-0', 'sat-1'), 2.0)
    """
    ns = int(num_satellites)
    if ns < 1:
        raise ValueError(f"num_satellites must be >= 1, got {ns}")
    rates = [1.0] * ns if slew_rates is None else list(slew_rates)
    settles = [2.0] * ns if settle_times is None else list(settle_times)
    if len(rates) != ns or len(settles) != ns:
        raise ValueError("slew_rates and settle_times need one entry per "
                         "satellite")
    geo, *per_sat = np.random.SeedSequence(seed).spawn(1 + ns)
    rng = np.random.default_rng(geo)
    targets = _random_targets(rng, int(num_targets), reward)
    parts = []
    for s in range(ns):
        sat_geo, plan_ss, eval_ss = per_sat[s].spawn(3)
        parts.append(_one_satellite(
            np.random.default_rng(sat_geo), targets, plan_ss, eval_ss,
            horizon=horizon, seed=seed,
            windows_per_target=windows_per_target,
            window_duration=window_duration,
            collect_duration=collect_duration, collect_step=collect_step,
            slew=SlewModel(float(rates[s]), float(settles[s])),
            max_off_nadir=max_off_nadir, timing_sigma=timing_sigma,
            num_scenarios=num_scenarios, num_evaluation=num_evaluation))
    names = [f"sat-{s}" for s in range(ns)]
    nt = int(num_targets)
    meta = _metadata(nt, seed, horizon, dict(parts[0][0].meta.scenario))
    inst = combine([p for p, _ in parts], names,
                   name=f"synthetic-fleet{ns}-{nt}-s{seed}",
                   scenario={**meta.scenario, "num_satellites": ns})
    return inst, combine_evaluations([e for _, e in parts], inst)


def _metadata(nt: int, seed: int, horizon: float, scenario: dict
              ) -> Metadata:
    return Metadata(
        name=f"synthetic-{nt}-s{seed}",
        epoch=_EPOCH,
        horizon=float(horizon),
        seed=int(seed),
        generator={"package": "tasking_opt", "version": __version__,
                   "module": "tasking_opt.engine.synthetic"},
        scenario=scenario,
    )


def _random_targets(rng: np.random.Generator, nt: int, reward: str
                    ) -> tuple[NDArray, NDArray, NDArray]:
    """Latitudes uniform on the sphere, longitudes and rewards."""
    lat = np.degrees(np.arcsin(rng.uniform(-1, 1, nt)))
    lon = rng.uniform(-180, 180, nt)
    rew = (
        np.ones(nt)
        if reward == "unit"
        else rng.integers(1, 11, nt).astype(float)
    )
    return lat, lon, rew


def _random_windows(rng: np.random.Generator, nt: int, horizon: float,
                    windows_per_target: float,
                    window_duration: tuple[float, float]
                    ) -> tuple[NDArray, NDArray, NDArray]:
    """Target, open and close of each window, sorted by open time (ms)."""
    per = np.maximum(1, rng.poisson(windows_per_target, nt))
    wt = np.repeat(np.arange(nt), per)
    dur = rng.uniform(*window_duration, wt.size)
    ws = rng.uniform(0, horizon - window_duration[1], wt.size)
    order = np.argsort(ws, kind="stable")
    wt, ws, dur = wt[order], ws[order], dur[order]
    ws = np.round(ws, 3)
    we = np.round(ws + dur, 3)
    return wt, ws, we


def _stepped_collects(ws: NDArray, we: NDArray, collect_duration: float,
                      collect_step: float) -> tuple[NDArray, NDArray, NDArray]:
    """Window, start and end of collects that start at window open, every
    ``collect_step``, and end inside the window."""
    ncol = np.floor((we - ws - collect_duration) / collect_step).astype(int) + 1
    ncol = np.maximum(ncol, 0)
    cw = np.repeat(np.arange(ws.size), ncol)
    k_in = ranges(0, ncol)
    cs = ws[cw] + k_in * collect_step
    ce = cs + collect_duration
    return cw, cs, ce


_ORBIT_RATE = np.radians(360.0 / 5700.0)  # rad/s, a 95-minute orbit


def _nadir(t: NDArray) -> NDArray:
    """Inertial nadir turning at the orbital rate."""
    return np.stack(
        [np.cos(_ORBIT_RATE * t), np.zeros_like(t), np.sin(_ORBIT_RATE * t)],
        axis=-1,
    )


def _line_of_sight(rng: np.random.Generator, ws: NDArray, we: NDArray,
                   cw: NDArray, cs: NDArray, ce: NDArray,
                   max_off_nadir: float, slew_rate: float
                   ) -> tuple[NDArray, NDArray]:
    """Line of sight at collect start and end: in each window it sweeps
    through the target's cone about a per-window axis, slower than the slew,
    so the compact transition structure is exact."""
    nw = ws.size
    mid = 0.5 * (ws + we)
    off = np.radians(rng.uniform(0, max_off_nadir, nw))
    az = rng.uniform(0, 2 * np.pi, nw)
    n_mid = _nadir(mid)
    side = _unit(np.cross(n_mid, [0.0, 1.0, 0.0]) + 1e-9)
    perp = np.cross(n_mid, side)
    tilt = np.cos(az)[:, None] * side + np.sin(az)[:, None] * perp
    base = _unit(np.cos(off)[:, None] * n_mid + np.sin(off)[:, None] * tilt)
    axis = _unit(np.cross(base, rng.normal(size=(nw, 3))))
    sweep = np.radians(rng.uniform(0.2, 0.7, nw) * slew_rate)  # rad/s

    def at(t: NDArray) -> NDArray:
        return _unit(_rotate(base[cw], axis[cw], sweep[cw] * (t - mid[cw])))

    return at(cs), at(ce)


@dataclass(frozen=True)
class _Shifts:
    """Scenario feasibility from a timing error per trajectory that grows
    with time since epoch, plus a small jitter of each window edge."""

    ws: NDArray
    we: NDArray
    cw: NDArray
    cs: NDArray
    ce: NDArray
    horizon: float
    timing_sigma: tuple[float, float]

    def feasible(self, ss: np.random.SeedSequence, k: int
                 ) -> NDArray[np.bool_]:
        """``(num_collects, k)``: the collect lies in its shifted window."""
        r = np.random.default_rng(ss)
        z = r.normal(size=k)  # one along-track error per trajectory
        s0, s1 = self.timing_sigma
        mid = 0.5 * (self.ws + self.we)
        sig = s0 + (s1 - s0) * (mid / self.horizon)
        shift = sig[:, None] * z[None, :]  # (nw, k), correlated
        # window edges also move a little on their own (cross-track error)
        jit = r.normal(scale=0.1 * s0 + 0.05 * sig[:, None],
                       size=(2, *shift.shape))
        lo = self.ws[:, None] + shift + jit[0]
        hi = self.we[:, None] + shift + jit[1]
        cw = self.cw
        return (self.cs[:, None] >= lo[cw]) & (self.ce[:, None] <= hi[cw])
