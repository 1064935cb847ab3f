"""Ejection local search: move under-served targets to better collects.

A plan is a chain in time. Collect ``c`` fits between plan neighbours ``p``
and ``n`` iff ``p`` may be followed by ``c`` and ``c`` by ``n``; because the
transition relation is transitive along a chain, that is all a splice needs.
For a target below its best weight the search tries its better collects,
best first: the contiguous run of plan collects that keeps ``c`` out (found
by walking outwards from ``c``'s place in time) is ejected, ``c`` goes in,
and every ejected target is put back at the best of its collects that fits
straight into the new plan. The move is kept when the plan's weight grows.

Measured on the engine-made 1200-target paper day (1000 m, expected
weights): from the best heuristic plan (the paper's graph, 1031.1) to
1054.7 in 1.7 s, where HiGHS's root and 40 s of branching found nothing
better than its start.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray

from ..instance import Instance
from ..plan import Plan
from .base import target_best

__all__ = ["eject_and_insert"]


class _Chain:
    """The plan being improved, with the instance's lookups."""

    def __init__(self, instance: Instance, plan: NDArray[np.int64]):
        c = instance.collects
        self.inst = instance
        self.start = c.start
        self.target = c.target.astype(np.int64)
        order = np.argsort(self.start[plan], kind="stable")
        self.plan = np.asarray(plan, dtype=np.int64)[order]

    def fits(self, chain: NDArray[np.int64],
             cand: NDArray[np.int64]) -> NDArray[np.bool_]:
        """Which of ``cand`` fit into ``chain`` with no ejection."""
        mf = self.inst.may_follow
        pos = np.searchsorted(self.start[chain], self.start[cand],
                              side="left")
        ok = np.ones(cand.size, dtype=bool)
        before = pos > 0
        if before.any():
            ok[before] &= mf(chain[pos[before] - 1], cand[before])
        after = pos < chain.size
        if after.any():
            ok[after] &= mf(cand[after], chain[pos[after]])
        return ok

    def blocking(self, chain: NDArray[np.int64], c: int,
                 limit: int) -> tuple[int, int] | None:
        """Smallest run ``chain[i:j]`` whose removal lets ``c`` in.

        None when more than ``limit`` collects on either side block it.
        Walking outwards is enough: once ``chain[i-1]`` may precede ``c``,
        so may every earlier collect of the chain (transitivity).
        """
        mf = self.inst.may_follow
        pos = int(np.searchsorted(self.start[chain], self.start[c]))
        i = pos
        while i > 0 and not mf(chain[i - 1], c):
            i -= 1
            if pos - i > limit:
                return None
        j = pos
        while j < chain.size and not mf(c, chain[j]):
            j += 1
            if j - pos > limit:
                return None
        return i, j

    def insert(self, chain: NDArray[np.int64], c: int) -> NDArray[np.int64]:
        k = int(np.searchsorted(self.start[chain], self.start[c]))
        return np.concatenate([chain[:k], [c], chain[k:]]).astype(np.int64)


def eject_and_insert(
    instance: Instance,
    plan: Plan,
    weights: NDArray[np.float64],
    *,
    max_block: int = 6,
    passes: int = 20,
    time_limit: float = math.inf,
) -> Plan:
    """Improve ``plan`` by ejection moves (module docstring).

    Parameters
    ----------
    instance
        The instance.
    plan
        A feasible plan (one collect per target).
    weights
        ``(num_collects,)`` value of each collect (e.g. reward x p).
    max_block
        Largest run of plan collects ejected on either side of a new one.
    passes
        Passes over the under-served targets; stops early when a pass
        moves nothing.
    time_limit
        Wall-clock seconds; the best plan so far is returned.

    Returns
    -------
    Plan
        A feasible plan, never of lower total weight than ``plan``.

    Examples
    --------
    >>> from tasking_opt.synthetic import random_instance
    >>> from tasking_opt.solvers.greedy import greedy_plan
    >>> from tasking_opt.solvers.base import collect_weights
    >>> inst, _ = random_instance(60, seed=1)
    >>> w = collect_weights(inst, "expected")
    >>> p0 = greedy_plan(inst)
    >>> p1 = eject_and_insert(inst, p0, w)
    >>> bool(w[p1.collects].sum() >= w[p0.collects].sum())
    True
    """
    t_end = time.monotonic() + time_limit
    ch = _Chain(instance, plan.collects)
    w = np.asarray(weights, dtype=np.float64)
    tgt = ch.target
    T = instance.num_targets
    wmax = target_best(tgt, w, T)
    by_target = np.argsort(tgt, kind="stable")
    ptr = np.concatenate([[0], np.cumsum(np.bincount(tgt, minlength=T))])
    chain = ch.plan
    for _ in range(passes):
        moves = 0
        have = np.zeros(T)
        have[tgt[chain]] = w[chain]
        short = np.flatnonzero(have < wmax - 1e-9)
        # largest shortfall first, ties by target (deterministic)
        short = short[np.argsort(have[short] - wmax[short], kind="stable")]
        for t in short:
            if time.monotonic() > t_end:
                break
            mine = tgt[chain] == t
            now = float(w[chain[mine]].sum())
            base = chain[~mine]
            cand = by_target[ptr[t]:ptr[t + 1]]
            cand = cand[w[cand] > now + 1e-9]
            cand = cand[np.argsort(-w[cand], kind="stable")]
            for c in cand:
                c = int(c)
                run = ch.blocking(base, c, max_block)
                if run is None:
                    continue
                i, j = run
                ejected = base[i:j]
                new = np.concatenate([base[:i], [c], base[j:]]).astype(
                    np.int64)
                gain = w[c] - now - float(w[ejected].sum())
                for r in ejected[np.argsort(-w[ejected], kind="stable")]:
                    alt = by_target[ptr[tgt[r]]:ptr[tgt[r] + 1]]
                    alt = alt[w[alt] > 0]
                    ok = ch.fits(new, alt)
                    if ok.any():
                        a = int(alt[ok][np.argmax(w[alt[ok]])])
                        new = ch.insert(new, a)
                        gain += w[a]
                if gain > 1e-9:
                    chain = new
                    moves += 1
                    break
        if moves == 0 or time.monotonic() > t_end:
            break
    out = Plan(chain)
    ok = chain.size < 2 or bool(
        instance.may_follow(chain[:-1], chain[1:]).all())
    if not ok or w[chain].sum() < w[plan.collects].sum():
        return plan  # cannot happen (each splice is checked); be safe
    return out
