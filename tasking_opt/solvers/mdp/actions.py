"""Action generation of the tasking MDP.

The state is the last collect taken (which fixes the time and the pointing)
and the set of targets collected. Its actions are the collects that may
follow the last one, start within the look-ahead horizon ``h`` after it ends,
and image a target not yet collected (SatelliteTasking.jl ``find_actions``
plus the transition constraints).

The candidates come from the compact transition structure: each CSR entry
of the last collect is a suffix of a window, cut at the horizon with one
``searchsorted``; the ``far`` suffix is cut at the first window opening
after the horizon. The per-collect candidate lists do not depend on the
collected set, so they are cached; the collected-target mask is applied
by the caller, vectorised.
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from ...instance import Instance

__all__ = ["ActionModel", "IndexCache"]

_SCAN = 4096  # collects examined per block when skipping an idle gap
#: Most collect indices the candidate cache holds (8 bytes each).
CACHE_ELEMENTS = 20_000_000


class IndexCache:
    """Index lists keyed by collect, at most ``capacity`` in all.

    The lists are pure functions of their key, so clearing the cache when
    it is full changes no decision; it bounds the memory on dense days
    (thousands of candidates a collect).

    Parameters
    ----------
    start
        ``(n,)`` start of each collect (for :meth:`forget_before`).
    capacity
        Most indices held; a list that would pass it clears the cache.

    Examples
    --------
    >>> cache = IndexCache(np.array([0.0, 10.0]), capacity=3)
    >>> cache.put(0, np.arange(2)); cache.put(1, np.arange(2))
    >>> cache.get(0) is None, cache.get(1).tolist()
    (True, [0, 1])
    """

    def __init__(self, start: NDArray[np.float64],
                 capacity: int = CACHE_ELEMENTS) -> None:
        self._lists: dict[int, NDArray[np.int64]] = {}
        self._held = 0
        self._start = start
        self.capacity = int(capacity)

    def get(self, key: int) -> NDArray[np.int64] | None:
        return self._lists.get(key)

    def put(self, key: int, value: NDArray[np.int64]) -> None:
        if self._held + value.size > self.capacity:
            self._lists.clear()
            self._held = 0
        self._lists[key] = value
        self._held += value.size

    def forget_before(self, t: float) -> None:
        """Drop the lists of collects starting before ``t``."""
        for k in [k for k in self._lists if k >= 0 and self._start[k] < t]:
            self._held -= self._lists.pop(k).size


class ActionModel:
    """Cached action candidates of every collect within a horizon.

    Parameters
    ----------
    instance
        The instance.
    horizon
        Look-ahead ``h``, s: actions start at most ``h`` after the last
        collect ends.
    cache_elements
        Capacity of the candidate cache (:class:`IndexCache`).

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> am = ActionModel(chain_instance(5), horizon=25.0)
    >>> am.candidates(0).tolist()
    [1, 2]
    >>> am.candidates(-1).tolist()  # before the first collect
    [0, 1, 2]
    """

    def __init__(self, instance: Instance, horizon: float,
                 cache_elements: int = CACHE_ELEMENTS) -> None:
        c = instance.collects
        self.instance = instance
        self.horizon = float(horizon)
        # the MDP's clock is the chain clock: time for one satellite; a
        # fleet's satellites' days one after another, so the decisions
        # run in chain order and the windows' starts stay sorted
        self.start = instance.chain_start
        self.end = instance.chain_end
        self.target = c.target.astype(np.int64)
        self.n = instance.num_collects
        self.wstart = instance.chain_window_start
        self.wptr = instance.transitions.window_ptr
        self.by_start = instance.by_start
        self.start_sorted = self.start[self.by_start]
        self._cache = IndexCache(self.start, cache_elements)

    def _upto(self, lo: int, t_max: float) -> int:
        """End of the index range from ``lo`` whose windows open by t_max."""
        w = int(np.searchsorted(self.wstart, t_max, side="right"))
        return max(lo, int(self.wptr[w]))

    def _sorted(self, idx: NDArray[np.int64]) -> NDArray[np.int64]:
        # time order, so that "first maximum" means "earliest"
        return idx[np.lexsort((idx, self.start[idx]))]

    def candidates(self, last: int) -> NDArray[np.int64]:
        """Collects that may follow ``last`` and start within the horizon.

        ``last = -1`` is the empty start state: every collect starting
        within ``h`` of the first collect. Sorted by start time.
        """
        hit = self._cache.get(last)
        if hit is not None:
            return hit
        if last < 0:
            t_max = float(self.start_sorted[0]) + self.horizon if self.n \
                else 0.0
            out = self._sorted(self.window_cut(0, t_max))
        else:
            tr = self.instance.transitions
            out = _candidates(
                last, float(self.end[last]) + self.horizon, tr.ptr,
                tr.first, tr.window, tr.far, self.wptr, self.wstart,
                self.start,
            )
        self._cache.put(last, out)
        return out

    def window_cut(self, lo: int, t_max: float) -> NDArray[np.int64]:
        """Collects with index >= lo that start at or before ``t_max``."""
        hi = self._upto(lo, t_max)
        idx = np.arange(lo, hi, dtype=np.int64)
        return idx[self.start[idx] <= t_max]

    def next_action(self, last: int, taken: NDArray[np.bool_]) -> float:
        """Start of the earliest collect of an untaken target that may
        follow ``last`` (inf if none): where an idle gap ends."""
        t0 = -np.inf if last < 0 else float(self.end[last])
        k = int(np.searchsorted(self.start_sorted, t0, side="left"))
        while k < self.n:
            blk = self.by_start[k:k + _SCAN]
            ok = ~taken[self.target[blk]]
            if last >= 0 and ok.any():
                ok[ok] = self.instance.may_follow(last, blk[ok])
            if ok.any():
                return float(self.start[blk[int(np.argmax(ok))]])
            k += _SCAN
        return np.inf

    def root_actions(
        self, last: int, taken: NDArray[np.bool_]
    ) -> NDArray[np.int64]:
        """Actions of the committed state, skipping idle gaps.

        The untaken candidates within the horizon; if there are none, the
        horizon is re-anchored at the start of the earliest collect that may
        follow (so the plan waits instead of ending). Empty only when no
        collect of an untaken target may follow ``last`` at all.
        """
        cand = self.candidates(last)
        cand = cand[~taken[self.target[cand]]]
        if cand.size:
            return cand
        t1 = self.next_action(last, taken)
        if not np.isfinite(t1):
            return cand
        t_max = t1 + self.horizon
        lo = int(np.searchsorted(self.start_sorted, t1, side="left"))
        hi = int(np.searchsorted(self.start_sorted, t_max, side="right"))
        blk = self.by_start[lo:hi]
        blk = blk[~taken[self.target[blk]]]
        if last >= 0 and blk.size:
            blk = blk[self.instance.may_follow(last, blk)]
        return self._sorted(blk)

    def forget_before(self, t: float) -> None:
        """Drop cached lists of collects starting before ``t`` (the plan
        never returns to them), bounding memory on long horizons."""
        self._cache.forget_before(t)


@numba.njit(cache=True, nogil=True)
def _candidates(last, t_max, ptr, first, window, far, wptr, wstart,
                start):  # pragma: no cover
    # compiled: a dense day has hundreds of window tails and thousands of
    # candidates a collect, too many for a Python loop per call
    n = start.shape[0]
    f = far[last]
    out = np.empty(64, dtype=np.int64)
    k = 0
    for e in range(ptr[last], ptr[last + 1] + 1):
        if e < ptr[last + 1]:
            lo = first[e]
            hi = min(wptr[window[e] + 1], f)
        elif f < n:
            lo = f  # the far suffix
            hi = n
        else:
            break
        if lo >= f:
            # the far suffix, cut at the first window opening after t_max
            # (as _upto); its windows interleave, so every start is tested
            hi = max(lo, wptr[np.searchsorted(wstart, t_max, side="right")])
            scan = True
        else:
            scan = False  # one window suffix, in time order
        for c in range(lo, hi):
            if start[c] > t_max:
                if scan:
                    continue
                break
            if k == out.shape[0]:
                grown = np.empty(2 * k, dtype=np.int64)
                grown[:k] = out
                out = grown
            out[k] = c
            k += 1
    out = np.sort(out[:k])
    # time order, ties by index: "first maximum" means "earliest"
    return out[np.argsort(start[out], kind="mergesort")]
