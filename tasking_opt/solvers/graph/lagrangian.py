"""Lagrangian relaxation of "each target at most once" on the DAG.

The problem is a longest path in the transition DAG with the side
constraints ``sum_{c of target t} x_c <= 1``. Relaxing them with
multipliers ``lambda_t >= 0`` gives

    L(lambda) = max over paths of sum_c (w_c - lambda_{t(c)}) x_c
                + sum_t lambda_t  >=  optimum,

one plain longest path per evaluation. A collect whose modified weight is
negative is never worth taking: skipping a collect keeps a path feasible
(the relation is transitive), so the weights are clipped at 0 without
changing ``L`` and the longest path stays valid for networkx too.

The multipliers follow the subgradient ``g_t = 1 - (times t is on the
path)`` with Polyak's step ``theta (L - LB) / ||g||^2`` (``theta`` halved
after ``patience`` iterations without a better bound). Every iteration's
path is repaired into a plan by keeping, for each target, its best collect
(dropping collects keeps feasibility by transitivity), then a greedy pass
inserts collects of untaken targets into the gaps. The best plan and the
lowest ``L`` are kept, so the gap between them is proven.

Starting from ``lambda_t = max_c w_c`` over the target's collects makes the
first bound the trivial one (every target at its best collect, agility
ignored) and every later one at least as good. The dual is degenerate when
several collects of a target share its best weight (p = 1 in the middle of
a window), so the bound improves slowly from there; a warm-start plan
(the paper's planner or greedy) gives Polyak's step a good target.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ...instance import Instance
from ..base import Timer
from ..chains import repair
from .longest import DagArrays, longest_path

PathSolver = Callable[[NDArray[np.float64]], tuple[float, list[int]]]

__all__ = ["LagrangianTrace", "fill_gaps", "lagrangian", "repair"]


@dataclass
class LagrangianTrace:
    """What the subgradient loop did."""

    iterations: int = 0
    lower: list[float] = field(default_factory=list)
    upper: list[float] = field(default_factory=list)
    stopped: str = "iterations"


def fill_gaps(
    instance: Instance, plan: NDArray[np.int64], weights: NDArray[np.float64]
) -> NDArray[np.int64]:
    """Insert collects of untaken targets between consecutive plan collects.

    One left-to-right pass: in each gap (before the first collect, between
    two, after the last) take the best-weighted collect that may follow the
    previous one and precede the next, then look again after it.

    Parameters
    ----------
    instance
        The instance.
    plan
        Feasible plan (no repeated target), in time order.
    weights
        ``(n,)`` collect weights; only positive ones are inserted.

    Returns
    -------
    numpy.ndarray
        The plan with insertions, still feasible.
    """
    c = instance.collects
    taken = np.zeros(instance.num_targets, dtype=bool)
    taken[c.target[plan]] = True
    order = np.argsort(c.start, kind="stable")
    s_sorted = c.start[order]
    out: list[int] = []
    seq = [int(x) for x in plan] + [-1]  # -1: end of horizon
    prev = -1
    for nxt in seq:
        while True:
            lo_t = -np.inf if prev < 0 else c.end[prev]
            hi_t = np.inf if nxt < 0 else c.start[nxt]
            lo = int(np.searchsorted(s_sorted, lo_t, side="left"))
            hi = int(np.searchsorted(s_sorted, hi_t, side="left"))
            if hi <= lo:
                break
            cand = order[lo:hi]
            cand = cand[(~taken[c.target[cand]]) & (weights[cand] > 0)
                        & (c.end[cand] <= hi_t)]
            if prev >= 0 and cand.size:
                cand = cand[instance.may_follow(prev, cand)]
            if nxt >= 0 and cand.size:
                cand = cand[instance.may_follow(cand, nxt)]
            if cand.size == 0:
                break
            best = int(cand[np.lexsort((c.start[cand], -weights[cand]))[0]])
            out.append(best)
            taken[c.target[best]] = True
            prev = best
        if nxt >= 0:
            out.append(nxt)
            prev = nxt
    return np.asarray(out, dtype=np.int64)


def lagrangian(
    instance: Instance,
    weights: NDArray[np.float64],
    *,
    iterations: int = 50,
    step: float = 2.0,
    patience: int = 5,
    gap: float = 1e-4,
    timer: Timer | None = None,
    path_solver: PathSolver | None = None,
    initial: NDArray[np.int64] | None = None,
    multipliers: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.int64], float, float, LagrangianTrace]:
    """Subgradient optimisation of the Lagrangian dual with plan repair.

    Parameters
    ----------
    instance
        The instance.
    weights
        ``(n,)`` collect weights (>= 0).
    iterations
        Maximum number of longest-path solves.
    step
        Initial Polyak factor ``theta`` (0 < theta <= 2 is the classic
        range).
    patience
        Iterations without a better bound before ``theta`` is halved.
    gap
        Stop once ``(UB - LB) / UB <= gap``.
    timer
        Stop when it expires.
    path_solver
        Longest path ``weights -> (value, path)``; default the own DP
        (:func:`~.longest.longest_path`).
    initial
        A feasible plan to start the lower bound from.
    multipliers
        ``(num_targets,)`` starting multipliers (default 0).

    Returns
    -------
    plan, lower, upper, trace
        Best plan, its weight, the best (lowest) dual bound and the log.
    """
    c = instance.collects
    tgt = c.target.astype(np.int64)
    nt = instance.num_targets
    w0 = np.asarray(weights, dtype=float)
    if path_solver is None:
        arrays = DagArrays(instance.transitions, c.start)

        def path_solver(x: NDArray[np.float64]) -> tuple[float, list[int]]:
            return longest_path(arrays, x)
    timer = timer or Timer()
    lam = (np.zeros(nt) if multipliers is None
           else np.array(multipliers, dtype=float))
    best_plan = (
        np.zeros(0, dtype=np.int64) if initial is None
        else np.asarray(initial, dtype=np.int64)
    )
    lb = float(w0[best_plan].sum()) if best_plan.size else 0.0
    ub = math.inf
    theta = step
    stall = 0
    trace = LagrangianTrace()
    for it in range(iterations):
        if timer.expired():
            trace.stopped = "time_limit"
            break
        wl = np.maximum(w0 - lam[tgt], 0.0)
        val, path = path_solver(wl)
        bound = val + float(lam.sum())
        trace.iterations = it + 1
        if bound < ub - 1e-12:
            ub, stall = bound, 0
        else:
            stall += 1
            if stall >= patience:
                theta, stall = theta / 2, 0
        plan = repair(path, tgt, w0)
        value = float(w0[plan].sum())
        # filling gaps costs several longest paths; only try it on repaired
        # paths that come close to the best plan
        if value > lb - 0.05 * abs(lb):
            plan = fill_gaps(instance, plan, w0)
            value = float(w0[plan].sum())
        if value > lb:
            lb, best_plan = value, plan
        trace.lower.append(lb)
        trace.upper.append(ub)
        if ub <= 0 or (ub - lb) <= gap * abs(ub):
            trace.stopped = "gap"
            break
        counts = np.bincount(tgt[path], minlength=nt) if path else (
            np.zeros(nt, dtype=np.int64))
        g = 1.0 - counts
        # multipliers at 0 with g > 0 cannot move: leave them out of the norm
        g[(lam <= 0) & (g > 0)] = 0.0
        norm = float(g @ g)
        if norm == 0:
            # the path is feasible and the multipliers complementary: no
            # subgradient direction is left
            trace.stopped = "stationary"
            break
        s = theta * (bound - lb) / norm
        lam = np.maximum(lam - s * g, 0.0)
    return best_plan, lb, ub, trace
