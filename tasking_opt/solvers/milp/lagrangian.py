"""A global upper bound for days too big for one LP: Lagrangian relaxation.

Dualising the at-most-one-per-target rows with multipliers ``lam >= 0``
leaves a longest path on the transition DAG with collect weights
``w_c - lam_t(c)``:

    L(lam) = sum_t lam_t + max_path sum_{c in path} (w_c - lam_t(c)) >= OPT

for *every* ``lam >= 0`` (weak duality), and ``min L`` equals the LP bound
of the flow formulation (the path polytope is integral). Subgradient
steps drive ``L`` down; each path, with repeated targets dropped, is also a
feasible plan.

The longest path runs on the compact structure without listing arcs. It
visits collects in decreasing start time in batches of width ``dt``, chosen
so that no collect of a batch can follow another (``dt`` below the shortest
collect) and no window has two collects in one batch. Successors are
``{start >= end + H}`` -- a suffix in start order, kept as a running
maximum -- plus, per compact entry, the tail of a window from ``first`` on,
kept as a running maximum along the window.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...instance import Instance
from ..base import Timer, target_best
from .subset import ranges

__all__ = ["LongestPath", "lagrangian_bound"]


class LongestPath:
    """Longest path over the transition DAG for any collect weights."""

    def __init__(self, instance: Instance) -> None:
        c, tr = instance.collects, instance.transitions
        n = instance.num_collects
        self.n = n
        self.order = np.lexsort((np.arange(n), c.start))  # by start
        self.s_sorted = c.start[self.order]
        self.pos = np.empty(n, dtype=np.int64)
        self.pos[self.order] = np.arange(n)
        self.q = np.searchsorted(
            self.s_sorted, c.end + instance.slew.horizon, side="left"
        )
        win = c.window.astype(np.int64)
        self.next_same = np.full(n, -1, dtype=np.int64)
        same = win[1:] == win[:-1]
        self.next_same[:-1][same] = np.arange(1, n)[same]
        dur = float((c.end - c.start).min()) if n else 1.0
        steps = np.diff(c.start)[same]
        dt = min(dur, float(steps.min()) if steps.size else dur) * 0.999
        bid = np.floor((self.s_sorted - self.s_sorted[0]) / dt).astype(
            np.int64
        ) if n else np.zeros(0, np.int64)
        cut = np.flatnonzero(np.diff(bid)) + 1
        self.bounds = np.concatenate([[0], cut, [n]]).astype(np.int64)
        # drop entries into windows of the collect's own target (no feasible
        # plan uses them; they let a relaxed path repeat a target cheaply)
        row = np.repeat(np.arange(n), np.diff(tr.ptr))
        keep = c.target[tr.first] != c.target[row]
        self.ptr = np.concatenate(
            [[0], np.cumsum(np.bincount(row[keep], minlength=n))]
        ).astype(np.int64)
        self.first = tr.first[keep].astype(np.int64)

    def solve(self, w: NDArray[np.float64]) -> tuple[float, NDArray]:
        """Best path value (>= 0, the empty path) and its collects."""
        n, o = self.n, self.order
        V = np.zeros(n)
        nxt = np.full(n, -1, dtype=np.int64)
        WS = np.full(n, -np.inf)  # best V over a collect and its window tail
        WA = np.full(n, -1, dtype=np.int64)
        SM = np.full(n + 1, -np.inf)  # best V over start positions >= i
        SA = np.full(n + 1, -1, dtype=np.int64)
        b = self.bounds
        for k in range(b.shape[0] - 2, -1, -1):
            lo, hi = int(b[k]), int(b[k + 1])
            cs = o[lo:hi]
            best = SM[self.q[cs]]
            arg = SA[self.q[cs]]
            cnt = self.ptr[cs + 1] - self.ptr[cs]
            if cnt.any():
                f = self.first[ranges(self.ptr[cs], cnt)]
                vals = WS[f]
                owner = np.repeat(np.arange(cs.shape[0]), cnt)
                # per-collect max over its entries
                srt = np.lexsort((vals, owner))
                last = np.cumsum(cnt) - 1
                has = cnt > 0
                top = srt[last[has]]
                better = vals[top] > best[has]
                hi_idx = np.flatnonzero(has)[better]
                best[hi_idx] = vals[top][better]
                arg[hi_idx] = WA[f[top][better]]
            pos_ = best > 0
            V[cs] = w[cs] + np.where(pos_, best, 0.0)
            nxt[cs] = np.where(pos_, arg, -1)
            ns = self.next_same[cs]
            tail = np.where(ns >= 0, WS[np.maximum(ns, 0)], -np.inf)
            take = V[cs] >= tail
            WS[cs] = np.where(take, V[cs], tail)
            WA[cs] = np.where(take, cs, WA[np.maximum(ns, 0)])
            # suffix maximum over start positions lo..hi-1
            seg = V[cs][::-1]
            run = np.maximum.accumulate(seg)[::-1]
            runarg = _running_argmax(seg)[::-1]
            nxt_best = SM[hi]
            use = run >= nxt_best
            SM[lo:hi] = np.where(use, run, nxt_best)
            SA[lo:hi] = np.where(use, cs[::-1][runarg], SA[hi])
        if n == 0 or SM[0] <= 0:
            return 0.0, np.zeros(0, dtype=np.int64)
        path = []
        c = int(SA[0])
        while c >= 0:
            path.append(c)
            c = int(nxt[c])
        return float(SM[0]), np.asarray(path, dtype=np.int64)


def _running_argmax(seg: NDArray) -> NDArray[np.int64]:
    """Index (into ``seg``) of the running maximum of ``seg``."""
    i = np.arange(seg.shape[0])
    is_new = np.concatenate([[True], seg[1:] > np.maximum.accumulate(seg)[:-1]])
    return np.maximum.accumulate(np.where(is_new, i, 0))


@dataclass
class LagrangianResult:
    """Best bound, the multipliers giving it, and the best repaired path."""

    bound: float
    lam: NDArray[np.float64]
    plan: NDArray[np.int64]
    plan_value: float
    iterations: int


def lagrangian_bound(
    instance: Instance,
    weight: NDArray[np.float64],
    *,
    lower: float = 0.0,
    iterations: int = 50,
    time_limit: float = math.inf,
    lam0: NDArray[np.float64] | None = None,
    theta: float = 0.25,
) -> LagrangianResult:
    """Subgradient minimisation of ``L(lam)``; every iterate is a bound.

    Parameters
    ----------
    instance
        The instance.
    weight
        ``(n,)`` objective weight of each collect (reward or reward x p).
    lower
        Value of a known feasible plan (for the Polyak step size).
    iterations, time_limit
        Stop after this many steps or seconds.
    lam0
        Starting multipliers per target (default 0: on a busy day the
        binding limit is time, not targets, and ``L(0)`` is already far
        below the trivial bound).
    theta
        Initial Polyak step factor (halved after 5 steps without a better
        bound).

    Returns
    -------
    LagrangianResult
        ``bound`` is the smallest ``L(lam)`` seen.
    """
    timer = Timer(time_limit)
    lp = LongestPath(instance)
    tgt = instance.collects.target.astype(np.int64)
    nt = instance.num_targets
    wmax = target_best(tgt, weight, nt)
    lam = (
        np.zeros(nt) if lam0 is None
        else np.asarray(lam0, dtype=float).copy()
    )
    # lam = max weight gives the trivial bound sum(wmax) (empty best path)
    best = float(wmax.sum())
    best_lam = wmax.copy()
    best_plan = np.zeros(0, dtype=np.int64)
    best_val = 0.0
    stall = 0
    it = 0
    for it in range(1, iterations + 1):  # noqa: B007 (count reported)
        val, path = lp.solve(weight - lam[tgt])
        L = float(lam.sum()) + val
        if best - 1e-9 > L:
            best, best_lam, stall = L, lam.copy(), 0
        else:
            stall += 1
            if stall >= 5:
                theta, stall = theta * 0.5, 0
                if theta < 1e-4:  # the steps no longer move the bound
                    break
        # repair: keep the first collect of each target on the path
        _, firsts = np.unique(tgt[path], return_index=True)
        feas = path[np.sort(firsts)]
        fv = float(weight[feas].sum())
        if fv > best_val:
            best_val, best_plan = fv, feas
        lower = max(lower, fv)
        g = np.ones(nt)
        np.subtract.at(g, tgt[path], 1.0)
        # multipliers of targets never on a path and already 0 stay put
        g[(lam <= 0) & (g > 0)] = 0.0
        norm = float(g @ g)
        if norm == 0 or best - lower <= 1e-9 * max(1.0, best):
            break
        step = theta * (L - lower) / norm
        lam = np.maximum(0.0, lam - step * g)
        if timer.remaining < 0:
            break
    return LagrangianResult(best, best_lam, best_plan, best_val, it)
