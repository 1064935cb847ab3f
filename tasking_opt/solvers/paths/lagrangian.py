"""Lagrangian relaxation of the target rows: bounds, multipliers, plans.

Dualising the at-most-one-per-target rows with multipliers ``lam >= 0``
leaves a longest path on the transition DAG with collect weights
``w_c - lam_t(c)``:

    L(lam) = sum_t lam_t + max_path sum_{c in path} (w_c - lam_t(c)) >= OPT

for *every* ``lam >= 0`` (weak duality), and ``min L`` equals the LP bound
of the flow formulation (the path polytope is integral). Projected
subgradient steps with Polyak's rule drive ``L`` down; each path, with
repeated targets dropped, is also a feasible plan.

The paths are *target-aware*: the structure of :mod:`.paths` drops entries
into a window of the collect's own target, which no feasible plan uses, so
the weights are not clipped at 0 (clipping would weaken ``L``). Each step
is one pass of the compiled chain DP (:mod:`tasking_opt.solvers.paths.chains`):
0.13 s on the engine-made 5,000-target day, where the numpy batch DP this
module used before took ~2 s.

:func:`subgradient` is the one loop; :func:`lagrangian_bound` runs it from
``lam = 0`` for the decompositions, and :mod:`.fixing` from the trivial
bound's multipliers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...instance import Instance
from ..base import Timer, target_best
from ..heuristics.local_search import fill_gaps
from .chains import repair
from .ngchains import NgChains
from .values import PathValues

__all__ = [
    "FILL_WITHIN", "Multipliers", "lagrangian_bound", "merged",
    "ng_subgradient", "subgradient",
]

# Repaired paths within this share of the best plan get their gaps filled
# (as in the graph solver's loop): filling is a few path passes' work.
FILL_WITHIN = 0.05


@dataclass
class Multipliers:
    """Best multipliers found, their bound and the best repaired plan."""

    lam: NDArray[np.float64]
    bound: float
    plan: NDArray[np.int64]
    plan_value: float
    iterations: int
    #: of ``iterations``, the steps on the ng relaxation
    ng_iterations: int = 0


def subgradient(
    pv: PathValues,
    w: NDArray[np.float64],
    tgt: NDArray[np.int64],
    num_targets: int,
    lower: float,
    *,
    iterations: int = 200,
    time_limit: float = math.inf,
    lam0: NDArray[np.float64] | None = None,
    theta: float = 1.0,
    patience: int = 10,
    instance: Instance | None = None,
) -> Multipliers:
    """Projected subgradient on ``L(lam)`` with Polyak steps.

    Parameters
    ----------
    pv
        Path values over the collects of ``w``.
    w
        ``(m,)`` weights of the collects of ``pv``.
    tgt
        ``(m,)`` target of each, in ``0..num_targets-1``.
    num_targets
        Number of targets.
    lower
        Value of a known plan: Polyak's target, and where to stop.
    iterations, time_limit
        Stop after this many longest paths or seconds.
    lam0
        Start (default: every target's best weight, whose bound is the
        trivial one, so that every later iterate can only improve on it).
    theta, patience
        Polyak factor, halved after ``patience`` steps without a better
        bound.
    instance
        The instance, when ``pv`` covers all its collects: a repaired path
        within :data:`FILL_WITHIN` of the best plan is then completed by
        :func:`~tasking_opt.solvers.heuristics.local_search.fill_gaps` (0.07 s on the
        synthetic 5,000-target day). On the engine's 16,868-target day
        the graph solver's filled paths reach 4596.0, where the repaired
        ones seeded the milp at ~4200.

    Returns
    -------
    Multipliers
        The multipliers with the smallest ``L`` seen.
    """
    if instance is not None and pv.m != instance.num_collects:
        raise ValueError(
            f"subgradient: gap filling needs whole-day path values "
            f"({instance.num_collects} collects), got {pv.m}")
    timer = Timer(time_limit)
    wmax = target_best(tgt, w, num_targets)
    lam = wmax.copy() if lam0 is None else np.asarray(lam0, float).copy()
    best, best_lam = math.inf, lam.copy()
    plan, plan_val = np.zeros(0, dtype=np.int64), -math.inf
    stall = 0
    it = last_gain = 0
    for it in range(1, iterations + 1):
        if it - last_gain > 5 * patience:
            # no better bound in 50 steps: on degenerate days (engine-made,
            # p = 1 for most collects) the dual sits at the trivial bound
            break
        val, path = pv.best_path(w - lam[tgt])
        L = val + float(lam.sum())
        if best - 1e-12 * max(1.0, abs(L)) > L:
            best, best_lam, stall = L, lam.copy(), 0
            last_gain = it
        else:
            stall += 1
            if stall >= patience:
                theta, stall = theta * 0.5, 0
        rep = repair(path, tgt, w)
        rv = float(w[rep].sum())
        if instance is not None and rv > plan_val - FILL_WITHIN * abs(
                plan_val):
            rep = fill_gaps(instance, rep, w)
            rv = float(w[rep].sum())
        if rv > plan_val:
            plan, plan_val = rep, rv
        lower = max(lower, rv)
        g = np.ones(num_targets)
        np.subtract.at(g, tgt[path], 1.0)
        g[(lam <= 0) & (g > 0)] = 0.0  # projected: lam = 0 cannot go lower
        norm = float(g @ g)
        if (norm == 0 or theta < 1e-6 or timer.expired()
                or best - lower <= 1e-9 * max(1.0, best)):
            break
        lam = np.maximum(0.0, lam - theta * (L - lower) / norm * g)
    return Multipliers(best_lam, best, plan, plan_val, it)


def lagrangian_bound(
    instance: Instance,
    weight: NDArray[np.float64],
    *,
    lower: float = 0.0,
    iterations: int = 50,
    time_limit: float = math.inf,
    lam0: NDArray[np.float64] | None = None,
    theta: float = 0.25,
    patience: int = 5,
    fill: bool = True,
    ng: bool = False,
) -> Multipliers:
    """Subgradient minimisation of ``L(lam)`` over a whole day.

    Parameters
    ----------
    instance
        The instance.
    weight
        ``(n,)`` objective weight of each collect (reward or reward x p).
    lower
        Value of a known feasible plan (Polyak's target).
    iterations, time_limit
        Stop after this many steps or seconds.
    lam0
        Starting multipliers per target (default 0: on a busy day the
        binding limit is time, not targets, and ``L(0)`` is already far
        below the trivial bound).
    theta, patience
        Initial Polyak factor, halved after ``patience`` steps without a
        better bound.
    fill
        Complete near-best repaired paths with ``fill_gaps`` (see
        :func:`subgradient`); off where the budget is a few seconds and
        the steps are the bound.
    ng
        Once the no-return steps stop (converged) with time left, go on
        from their best multipliers on the ng relaxation
        (:func:`ng_subgradient`) until ``time_limit``.

    Returns
    -------
    Multipliers
        ``bound``: the smallest ``L(lam)`` seen, never above the trivial
        bound (every target at its best collect).
    """
    timer = Timer(time_limit)
    tgt = instance.collects.target.astype(np.int64)
    nt = instance.num_targets
    pv = PathValues(instance)
    lam = np.zeros(nt) if lam0 is None else np.asarray(lam0, dtype=float)
    mult = subgradient(
        pv, weight, tgt, nt, lower, iterations=iterations,
        time_limit=timer.remaining, lam0=lam, theta=theta, patience=patience,
        instance=instance if fill else None,
    )
    if ng and timer.remaining > 0:
        more = ng_subgradient(instance, pv, weight, mult.lam,
                              max(lower, mult.plan_value), timer.remaining,
                              fill)
        mult = merged(mult, more)
    wmax = target_best(tgt, weight, nt)
    if float(wmax.sum()) < mult.bound:
        # lam = max weight gives the trivial bound (the empty best path)
        mult.bound, mult.lam = float(wmax.sum()), wmax
    return mult


def ng_subgradient(
    instance: Instance, pv: PathValues, w: NDArray[np.float64],
    lam0: NDArray[np.float64], lower: float, time_limit: float,
    fill: bool = True,
) -> Multipliers:
    """Subgradient steps on the ng relaxation (chains that remember the
    open windows they visited, :class:`~tasking_opt.solvers.paths.ngchains.
    NgChains`) from ``lam0``, the converged no-return multipliers.

    Small steps (``theta = 0.1``): the no-return multipliers are already
    close. Synthetic 5,000-target day, 300 s from them: bound 3745.4
    against 3786.8 (114 steps of ~2.6 s); on a 625-target 3-h day of the
    same density 474.4 against 478.9, and its repaired paths gave 453.5,
    where a 300-s clique MILP stopped at 442.1.

    Parameters
    ----------
    instance, pv
        The instance and its whole-day path values (their chain structure
        is reused).
    w
        ``(n,)`` collect weights.
    lam0
        Starting multipliers per target.
    lower
        Value of a known plan (Polyak's target).
    time_limit
        Seconds.
    fill
        Gap-fill near-best repaired paths (:func:`subgradient`).
    """
    tgt = instance.collects.target.astype(np.int64)
    out = subgradient(
        NgChains.of_instance(instance, pv.chains), w, tgt,
        instance.num_targets, lower, iterations=1_000_000,
        time_limit=time_limit, lam0=lam0, theta=0.1, patience=10,
        instance=instance if fill else None,
    )
    out.ng_iterations = out.iterations
    return out


def merged(a: Multipliers, b: Multipliers) -> Multipliers:
    """The better bound (with its multipliers) and the better plan of two
    subgradient runs; iterations add up."""
    best = a if a.bound <= b.bound else b
    plan = a if a.plan_value >= b.plan_value else b
    return Multipliers(best.lam, best.bound, plan.plan, plan.plan_value,
                       a.iterations + b.iterations,
                       a.ng_iterations + b.ng_iterations)
