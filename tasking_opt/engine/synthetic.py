"""Synthetic instances without an orbit: for tests, examples and solver work.

:func:`random_instance` mimics what the orbit engine produces: windows of a
few minutes spread over the horizon, collects stepped through each window,
line-of-sight vectors that turn slower than the slew rate (so the compact
transition structure is exact), and scenarios in which every window is
shifted by one along-track timing error per scenario that grows with time
since epoch, as an orbit error does. :func:`chain_instance` is the smallest
instance with an obvious optimum.
"""

from __future__ import annotations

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

__all__ = ["chain_instance", "random_instance"]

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

    Returns
    -------
    instance, evaluation
        The instance and its held-out scenarios.
    """
    root = np.random.SeedSequence(seed)
    geo, plan_ss, eval_ss = root.spawn(3)
    rng = np.random.default_rng(geo)

    nt = int(num_targets)
    lat = np.degrees(np.arcsin(rng.uniform(-1, 1, nt)))
    lon = rng.uniform(-180, 180, nt)
    rew = (
        np.ones(nt)
        if reward == "unit"
        else rng.integers(1, 11, nt).astype(float)
    )
    per = np.maximum(1, rng.poisson(windows_per_target, nt))
    wt = np.repeat(np.arange(nt), per)
    dur = rng.uniform(*window_duration, wt.size)
    ws = rng.uniform(0, horizon - window_duration[1], wt.size)
    order = np.argsort(ws, kind="stable")
    wt, ws, dur = wt[order], ws[order], dur[order]
    ws = np.round(ws, 3)
    we = np.round(ws + dur, 3)

    # collects: start at window open, every collect_step, ending inside
    ncol = np.floor((we - ws - collect_duration) / collect_step).astype(int) + 1
    ncol = np.maximum(ncol, 0)
    cw = np.repeat(np.arange(wt.size), ncol)
    k_in = ranges(0, ncol)
    cs = ws[cw] + k_in * collect_step
    ce = cs + collect_duration

    # geometry: nadir turns at the orbital rate in the inertial frame; in each
    # window the line of sight sweeps through the target's cone at a rate
    # below the slew rate, about a per-window axis.
    orbit_rate = np.radians(360.0 / 5700.0)
    def nadir(t: NDArray) -> NDArray:
        return np.stack(
            [np.cos(orbit_rate * t), np.zeros_like(t), np.sin(orbit_rate * t)],
            axis=-1,
        )
    mid = 0.5 * (ws + we)
    off = np.radians(rng.uniform(0, max_off_nadir, wt.size))
    az = rng.uniform(0, 2 * np.pi, wt.size)
    n_mid = nadir(mid)
    side = _unit(np.cross(n_mid, [0.0, 1.0, 0.0]) + 1e-9)
    perp = np.cross(n_mid, side)
    tilt = np.cos(az)[:, None] * side + np.sin(az)[:, None] * perp
    base = _unit(np.cos(off)[:, None] * n_mid + np.sin(off)[:, None] * tilt)
    axis = _unit(np.cross(base, rng.normal(size=(wt.size, 3))))
    sweep = np.radians(rng.uniform(0.2, 0.7, wt.size) * slew_rate)  # rad/s
    def los_at(t: NDArray) -> NDArray:
        return _unit(_rotate(base[cw], axis[cw], sweep[cw] * (t - mid[cw])))
    ls, le = los_at(cs), los_at(ce)

    slew = SlewModel(slew_rate, settle)
    trans, dropped = build_transitions(cw, cs, ce, ls, le, slew, wt.size)
    if dropped:  # pragma: no cover - sweep < slew rate keeps this exact
        raise RuntimeError(f"synthetic geometry dropped {dropped} transitions")

    def scenarios(ss: np.random.SeedSequence, k: int) -> NDArray[np.bool_]:
        r = np.random.default_rng(ss)
        z = r.normal(size=k)  # one along-track error per trajectory
        s0, s1 = timing_sigma
        sig = s0 + (s1 - s0) * (mid / horizon)
        shift = sig[:, None] * z[None, :]  # (nw, k), correlated
        # window edges also move a little on their own (cross-track error)
        jit = r.normal(scale=0.1 * s0 + 0.05 * sig[:, None], size=(2, *shift.shape))
        lo = ws[:, None] + shift + jit[0]
        hi = we[:, None] + shift + jit[1]
        return (cs[:, None] >= lo[cw]) & (ce[:, None] <= hi[cw])

    meta_kw = dict(
        epoch=_EPOCH,
        horizon=float(horizon),
        seed=int(seed),
        generator={"package": "tasking_opt", "version": __version__,
                   "module": "tasking_opt.engine.synthetic"},
        scenario={
            "kind": "synthetic", "num_targets": nt,
            "collect_duration": collect_duration,
            "collect_step": collect_step, "timing_sigma": list(timing_sigma),
        },
    )
    name = f"synthetic-{nt}-s{seed}"
    inst = Instance(
        Targets(tuple(f"S{i:05d}" for i in range(nt)), lat, lon,
                np.zeros(nt), rew),
        Windows(wt, ws, we),
        Collects(wt[cw], cw, cs, ce, ls, le),
        slew,
        trans,
        scenarios(plan_ss, num_scenarios),
        Metadata(name=name, **meta_kw),  # type: ignore[arg-type]
    )
    ev = EvaluationSet(
        inst.fingerprint,
        scenarios(eval_ss, num_evaluation),
        Metadata(name=name, **meta_kw),  # type: ignore[arg-type]
    )
    return inst, ev
