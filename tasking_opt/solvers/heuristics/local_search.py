"""Ejection local search: move under-served targets to better collects.

A plan is a chain in time. Collect ``c`` fits between plan neighbours ``p``
and ``n`` iff ``p`` may be followed by ``c`` and ``c`` by ``n``; because the
transition relation is transitive along a chain, that is all a splice needs.
For a target below its best weight the search tries its better collects,
best first: the contiguous run of plan collects that keeps ``c`` out (found
by walking outwards from ``c``'s place in time) is ejected, ``c`` goes in,
and every ejected target is put back at the best of its collects that fits
straight into the new plan. The move is kept when the plan's weight grows.
On paper-sized days it lifts the best heuristic plan by a few percent in
seconds, which a MILP's root and early branching often do not match.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray

from ...instance import Instance
from ...plan import Plan
from ..base import target_best

__all__ = ["eject_and_insert", "fill_gaps", "iterated_ejection"]

#: alternatives of a target that fits nowhere tried with their own ejection
_DEEP_TRIES = 8
#: after a kick, targets with a collect this close (s) to the kicked run
#: are polished again
KICK_MARGIN_S = 300.0


def _splice(chain: NDArray[np.int64], i: int, j: int,
            c: int) -> NDArray[np.int64]:
    """``chain`` with ``chain[i:j]`` replaced by collect ``c``."""
    return np.concatenate([chain[:i], [c], chain[j:]]).astype(np.int64)


class _Chain:
    """The instance's lookups for the search, computed once per search."""

    def __init__(self, instance: Instance, weights: NDArray[np.float64]):
        c = instance.collects
        self.inst = instance
        # the chain clock: time order within a satellite, satellites one
        # after another (the time itself for one satellite)
        self.start = instance.chain_start
        self.target = c.target.astype(np.int64)
        self.w = np.asarray(weights, dtype=np.float64)
        T = instance.num_targets
        self.wmax = target_best(self.target, self.w, T)
        self.by_start = instance.by_start
        self.start_sorted = self.start[self.by_start]
        self.by_target = np.argsort(self.target, kind="stable")
        self.ptr = np.concatenate(
            [[0], np.cumsum(np.bincount(self.target, minlength=T))])

    def targets_between(self, t0: float, t1: float) -> NDArray[np.int64]:
        """Targets with a collect starting in ``[t0, t1]``."""
        lo, hi = np.searchsorted(self.start_sorted, [t0, t1], side="left")
        return np.unique(self.target[self.by_start[lo:hi]])

    def of_target(self, t: int) -> NDArray[np.int64]:
        """The collects of target ``t``."""
        return self.by_target[self.ptr[t]:self.ptr[t + 1]]

    def sorted(self, plan: Plan) -> NDArray[np.int64]:
        """The plan's collects in time order."""
        g = np.asarray(plan.collects, dtype=np.int64)
        return g[np.argsort(self.start[g], kind="stable")]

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


def _put_back(
    ch: _Chain, chain: NDArray[np.int64], ejected: NDArray[np.int64],
    need: float, depth: int = 0,
) -> tuple[NDArray[np.int64], float]:
    """Re-insert the ejected targets, heaviest first; the weight put back.

    One vectorised test finds every alternative collect that fits into
    ``chain``. Without ``depth`` insertions can only remove fits, so the
    best fitting weight per target bounds what can come back, and the move
    is dropped at once when that bound does not reach ``need``. Each chosen
    collect is checked again against its neighbours when it goes in. With
    ``depth``, a target that fits nowhere may itself eject one collect on
    each side of one of its alternatives, whose targets are put back in
    turn (``depth - 1``), when that adds weight.
    """
    tgt, w = ch.target, ch.w
    ej = ejected[np.argsort(-w[ejected], kind="stable")]
    alts = [ch.of_target(tgt[r]) for r in ej]
    alts = [a[w[a] > 0] for a in alts]
    ok = ch.fits(chain, np.concatenate(alts))
    oks = np.split(ok, np.cumsum([a.size for a in alts])[:-1])
    best = [float(w[a[o]].max()) if o.any() else 0.0
            for a, o in zip(alts, oks, strict=True)]
    if depth == 0 and sum(best) <= need + 1e-9:
        return chain, 0.0
    back = 0.0
    for a, o in zip(alts, oks, strict=True):
        done = False
        cand = a[o]
        for x in cand[np.argsort(-w[cand], kind="stable")]:
            x = int(x)
            if ch.fits(chain, np.array([x]))[0]:
                k = int(np.searchsorted(ch.start[chain], ch.start[x]))
                chain = _splice(chain, k, k, x)
                back += float(w[x])
                done = True
                break
        if done or depth == 0:
            continue
        for x in a[np.argsort(-w[a], kind="stable")][:_DEEP_TRIES]:
            x = int(x)
            run = ch.blocking(chain, x, 1)
            if run is None or run[0] == run[1]:
                continue
            i, j = run
            ej2 = chain[i:j]
            lost = float(w[ej2].sum())
            if w[x] - lost + float(ch.wmax[tgt[ej2]].sum()) <= 1e-9:
                continue  # cannot add weight even if all come back
            new, back2 = _put_back(ch, _splice(chain, i, j, x), ej2,
                                   lost - float(w[x]), depth - 1)
            if w[x] - lost + back2 > 1e-9:
                chain = new
                back += float(w[x]) - lost + back2
                break
    return chain, back


def eject_and_insert(
    instance: Instance,
    plan: Plan,
    weights: NDArray[np.float64],
    *,
    max_block: int = 6,
    depth: int = 0,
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
    depth
        How many levels deep an ejected target that fits nowhere may eject
        one collect on each side in turn (0: put back where it fits only);
        each level gains a little at several times the cost.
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
    >>> from tasking_opt.engine.synthetic import random_instance
    >>> from tasking_opt.solvers.heuristics.greedy import greedy_plan
    >>> from tasking_opt.solvers.base import collect_weights
    >>> inst, _ = random_instance(60, seed=1)
    >>> w = collect_weights(inst, "expected")
    >>> p0 = greedy_plan(inst)
    >>> p1 = eject_and_insert(inst, p0, w)
    >>> bool(w[p1.collects].sum() >= w[p0.collects].sum())
    True
    """
    ch = _Chain(instance, weights)
    return Plan(_polish(ch, ch.sorted(plan), max_block, depth, passes,
                        time_limit))


def _polish(
    ch: _Chain, chain: NDArray[np.int64], max_block: int, depth: int,
    passes: int, time_limit: float, only: NDArray[np.bool_] | None = None,
) -> NDArray[np.int64]:
    """:func:`eject_and_insert` on the time-ordered ``chain`` (for the
    targets flagged in ``only``, default all)."""
    t_end = time.monotonic() + time_limit
    w, tgt, wmax = ch.w, ch.target, ch.wmax
    start = chain
    for _ in range(passes):
        moves = 0
        have = np.zeros(wmax.shape[0])
        have[tgt[chain]] = w[chain]
        short = np.flatnonzero((have < wmax - 1e-9) if only is None
                               else (have < wmax - 1e-9) & only)
        # largest shortfall first, ties by target (deterministic)
        short = short[np.argsort(have[short] - wmax[short], kind="stable")]
        for t in short:
            if time.monotonic() > t_end:
                break
            mine = tgt[chain] == t
            now = float(w[chain[mine]].sum())
            base = chain[~mine]
            cand = ch.of_target(t)
            cand = cand[w[cand] > now + 1e-9]
            cand = cand[np.argsort(-w[cand], kind="stable")]
            for c in cand:
                c = int(c)
                run = ch.blocking(base, c, max_block)
                if run is None:
                    continue
                i, j = run
                ejected = base[i:j]
                new = _splice(base, i, j, c)
                gain = w[c] - now - float(w[ejected].sum())
                if ejected.size:
                    new, back = _put_back(ch, new, ejected, -gain, depth)
                    gain += back
                if gain > 1e-9:
                    chain = new
                    moves += 1
                    break
        if moves == 0 or time.monotonic() > t_end:
            break
    ok = chain.size < 2 or bool(
        ch.inst.may_follow(chain[:-1], chain[1:]).all())
    if not ok or w[chain].sum() < w[start].sum():
        return start  # cannot happen (each splice is checked); be safe
    return chain


def iterated_ejection(
    instance: Instance,
    plan: Plan,
    weights: NDArray[np.float64],
    *,
    kicks: int = 100,
    kick_size: int = 15,
    seed: int = 0,
    time_limit: float = math.inf,
    stop_at: float = math.inf,
    focus: NDArray[np.bool_] | None = None,
) -> Plan:
    """Iterated local search: kick the plan, polish again, keep the best.

    The plan is first polished by :func:`eject_and_insert`. Each kick
    removes ``kick_size`` consecutive plan collects at a seeded random
    place; three passes of :func:`eject_and_insert` then refill the
    plan, often with the freed targets elsewhere and other targets in
    their place. The result replaces the best plan when its weight is
    higher. The number of kicks, not the clock, ends the search, so the
    result depends on ``seed`` only (``time_limit`` is a safety cap).

    Parameters
    ----------
    instance, plan, weights
        As for :func:`eject_and_insert`.
    kicks
        How many kicks.
    kick_size
        Plan collects removed by one kick.
    seed
        Seed of the kick positions.
    time_limit
        Wall-clock cap, s, on the whole search.
    stop_at
        Stop once the plan weighs this much (a known upper bound: no
        kick can do better).
    focus
        ``(num_targets,)`` targets the kicks remove and the polish tries
        to improve (default all). Other targets' collects move only when
        they block one of these (never across conflict components).

    Returns
    -------
    Plan
        A feasible plan, never of lower total weight than ``plan``.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> inst = chain_instance(3)
    >>> from tasking_opt.plan import Plan
    >>> iterated_ejection(inst, Plan([1]), np.ones(3), kicks=2).collects.tolist()
    [0, 1, 2]
    """
    t_end = time.monotonic() + time_limit
    ch = _Chain(instance, weights)
    w = ch.w
    best = _polish(ch, ch.sorted(plan), 6, 0, 20, time_limit, focus)
    value = float(w[best].sum())
    margin = KICK_MARGIN_S
    rng = np.random.default_rng(seed)
    for _ in range(kicks):
        left = t_end - time.monotonic()
        if left <= 0 or value >= stop_at - 1e-9 * max(1.0, abs(stop_at)):
            break
        # kick_size consecutive plan collects (of focus targets)
        pos = (np.arange(best.size) if focus is None
               else np.flatnonzero(focus[ch.target[best]]))
        if pos.size == 0:
            break
        k = int(rng.integers(0, max(pos.size - kick_size, 1)))
        sel = pos[k:k + kick_size]
        kicked = np.delete(best, sel)
        only = _around_kick(ch, best, sel, margin, focus)
        cand = _polish(ch, kicked, 6, 0, 3, left, only)
        v = float(w[cand].sum())
        if v > value + 1e-9:
            best, value = cand, v
    return Plan(best)


def _around_kick(
    ch: _Chain,
    best: NDArray[np.int64],
    sel: NDArray[np.int64],
    margin: float,
    focus: NDArray[np.bool_] | None,
) -> NDArray[np.bool_]:
    """Targets the polish may change after kicking ``best[sel]``: the freed
    ones and those with a collect between the kicked run's plan neighbours
    (a whole-plan pass would cost far more than the kick gains)."""
    i, j = int(sel[0]), int(sel[-1]) + 1
    t0 = ch.start[best[i - 1]] if i > 0 else -math.inf
    t1 = ch.start[best[j]] if j < best.size else math.inf
    only = np.zeros(ch.wmax.shape[0], dtype=bool)
    only[ch.targets_between(t0 - margin, t1 + margin)] = True
    only[ch.target[best[sel]]] = True
    if focus is not None:
        only &= focus
    return only


def fill_gaps(
    instance: Instance, plan: NDArray[np.int64], weights: NDArray[np.float64],
    deadline: float | None = None,
) -> NDArray[np.int64]:
    """Insert collects of untaken targets between consecutive plan collects.

    One left-to-right pass: in each gap (before the first collect, between
    two, after the last) take the best-weighted collect that may follow the
    previous one and precede the next, then look again after it. Past
    ``deadline`` (a :func:`time.monotonic` value) the gaps left are kept
    as they are, and so is the rest of the gap being filled (a pass over
    a 736,373-collect day takes about a second where the plan's gaps are
    short; filling a near-empty plan, minutes).

    Parameters
    ----------
    instance
        The instance.
    plan
        Feasible plan (no repeated target), in time order.
    weights
        ``(n,)`` collect weights; only positive ones are inserted.
    deadline
        When to stop inserting (None: never).

    Returns
    -------
    numpy.ndarray
        The plan with insertions, still feasible.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> inst = chain_instance(3)
    >>> fill_gaps(inst, np.array([1]), np.ones(3)).tolist()
    [0, 1, 2]
    """
    c = instance.collects
    taken = np.zeros(instance.num_targets, dtype=bool)
    taken[c.target[plan]] = True
    order = instance.by_start
    # the chain clock (time for one satellite): a fleet's gaps include the
    # hand-over from one satellite's day to the next
    start, end = instance.chain_start, instance.chain_end
    s_sorted = start[order]
    out: list[int] = []
    seq = [int(x) for x in plan] + [-1]  # -1: end of horizon
    prev = -1
    for k, nxt in enumerate(seq):
        if deadline is not None and time.monotonic() >= deadline:
            # the rest of the plan as it was
            out.extend(int(x) for x in seq[k:-1])
            break
        while True:
            if deadline is not None and time.monotonic() >= deadline:
                # each insertion scans the gap: a long one (a path of a
                # few collects over a big day) holds thousands of them
                break
            lo_t = -np.inf if prev < 0 else end[prev]
            hi_t = np.inf if nxt < 0 else start[nxt]
            lo = int(np.searchsorted(s_sorted, lo_t, side="left"))
            hi = int(np.searchsorted(s_sorted, hi_t, side="left"))
            if hi <= lo:
                break
            cand = order[lo:hi]
            cand = cand[(~taken[c.target[cand]]) & (weights[cand] > 0)
                        & (end[cand] <= hi_t)]
            if prev >= 0 and cand.size:
                cand = cand[instance.may_follow(prev, cand)]
            if nxt >= 0 and cand.size:
                cand = cand[instance.may_follow(cand, nxt)]
            if cand.size == 0:
                break
            best = int(cand[np.lexsort((start[cand], -weights[cand]))[0]])
            out.append(best)
            taken[c.target[best]] = True
            prev = best
        if nxt >= 0:
            out.append(nxt)
            prev = nxt
    return np.asarray(out, dtype=np.int64)
