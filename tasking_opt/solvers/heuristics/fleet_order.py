"""Decisions in time order across a fleet (docs/fleets.md).

A fleet plan is one chain (satellite 0's block, then satellite 1's, ...),
and a sequential planner that walks that chain decides satellite 0's whole
day before satellite 1's: on a day where satellite 0 alone can reach every
target it takes them all, at whatever probability. Deciding in time order
instead keeps one *cursor* (last chosen collect, or none) per satellite;
at each step the candidates of satellite ``s`` are the collects of its
block that may follow its cursor, and the decision is made at the
earliest real start among all satellites' candidates, over the candidates
of every satellite near that time. The chosen collect advances its own
satellite's cursor.

For one satellite the planners keep their own code path (same plans, bit
for bit); these helpers serve fleets.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from ...instance import Instance

_CHUNK = 2048  # candidates a scan of a satellite's day reads at a time

__all__ = ["FLEET_ORDERS", "FleetCursors", "chain_ordered"]

#: Values of the planners' ``fleet_order`` option: ``time`` decides in
#: time order across the fleet, ``chain`` walks the chain (satellite 0's
#: day first), the order before fleets were planned in time order.
FLEET_ORDERS = ("time", "chain")


def chain_ordered(instance: Instance,
                  collects: Sequence[int] | NDArray[np.int64]
                  ) -> NDArray[np.int64]:
    """``collects`` (each satellite's in time order, satellites
    interleaved) put in chain order: by satellite, each satellite's in the
    order given.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import random_fleet_instance
    >>> inst = random_fleet_instance(6, 2, horizon=3600.0, seed=1)[0]
    >>> lo = int(inst.satellite_collect_ptr[1])
    >>> chain_ordered(inst, [lo, 0]).tolist() == [0, lo]
    True
    """
    idx = np.asarray(collects, dtype=np.int64)
    sat = instance.collect_satellite[idx]
    return idx[np.argsort(sat, kind="stable")]


class FleetCursors:
    """Per-satellite cursors of a plan decided in time order.

    Parameters
    ----------
    instance
        The fleet's day.
    prefix
        Collects already chosen (each satellite's in time order, in any
        interleaving): they set the cursors.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import random_fleet_instance
    >>> inst = random_fleet_instance(6, 2, horizon=3600.0, seed=1)[0]
    >>> cur = FleetCursors(inst)
    >>> cur.cursor.tolist()
    [-1, -1]
    """

    def __init__(self, instance: Instance,
                 prefix: Sequence[int] | NDArray[np.int64] = ()) -> None:
        self.instance = instance
        self.ptr = instance.satellite_collect_ptr
        self.sat = instance.collect_satellite
        self.start = instance.collects.start  # real time, not chain clock
        # each collect's window opening: nondecreasing in index within a
        # block, a lower bound on the collect's start and end
        self.wstart = instance.windows.start[instance.collects.window]
        n_sat = instance.num_satellites
        self.cursor = np.full(n_sat, -1, dtype=np.int64)
        # each satellite's live candidates: recomputed only when its own
        # cursor moves, pruned in place by monotone filters
        self._cand: list[NDArray[np.int64] | None] = [None] * n_sat
        self.chosen: list[int] = []
        for a in prefix:
            self.advance(int(a))

    def _successors(self, s: int) -> NDArray[np.int64]:
        """Collects of satellite ``s``'s block that may follow its
        cursor (its whole block before its first collect)."""
        lo, hi = int(self.ptr[s]), int(self.ptr[s + 1])
        c = int(self.cursor[s])
        if c < 0:
            return np.arange(lo, hi, dtype=np.int64)
        # the ranges cut at the block's end: the far suffix runs on over
        # the later satellites' blocks (a whole fleet day of indices)
        parts = [np.arange(a, min(b, hi), dtype=np.int64) for a, b
                 in self.instance.transitions.successor_ranges(c) if a < hi]
        return (np.concatenate(parts) if parts
                else np.zeros(0, dtype=np.int64))

    def candidates(
        self, keep: Callable[[NDArray[np.int64]], NDArray[np.bool_]]
    ) -> NDArray[np.int64]:
        """Every satellite's candidates that pass ``keep``, satellite by
        satellite. ``keep`` must be monotone (a collect it drops stays
        dropped while the cursor stays), so the drops are remembered."""
        parts = []
        for s in range(self.cursor.size):
            cand = self._cand[s]
            if cand is None:
                cand = self._successors(s)
            cand = cand[keep(cand)]
            self._cand[s] = cand
            parts.append(cand)
        return np.concatenate(parts) if parts else np.zeros(0, np.int64)

    def front(
        self, keep: Callable[[NDArray[np.int64]], NDArray[np.bool_]],
        key: NDArray[np.float64], slack: float,
        anchor: Callable[[NDArray[np.int64]], NDArray[np.bool_]] | None
        = None,
    ) -> NDArray[np.int64]:
        """Every satellite's candidates that pass ``keep`` and may have
        ``key`` (a collect start or end, real time) within ``slack`` of
        the satellite's smallest ``key`` among its ``anchor`` candidates
        (all kept ones by default); a superset, satellite by satellite.

        A satellite's candidates are in index order, which is the order
        of their windows' starts, and a collect starts and ends after its
        window opens: the scan stops at the first chunk past the bound, so
        a step reads the head of each satellite's day, not all of it (a
        dense fleet day has ~10^5 candidates a satellite). ``keep`` must be
        monotone; the scanned drops are remembered.
        """
        parts = []
        for s in range(self.cursor.size):
            cand = self._cand[s]
            if cand is None:
                cand = self._successors(s)
            kept, pos, bound, dropped = [], 0, np.inf, False
            while pos < cand.size:
                chunk = cand[pos:pos + _CHUNK]
                pos += chunk.size
                ok = keep(chunk)
                if not ok.all():
                    dropped = True
                    chunk = chunk[ok]
                kept.append(chunk)
                a = chunk if anchor is None else chunk[anchor(chunk)]
                if a.size:
                    bound = min(bound, float(key[a].min()) + slack)
                if chunk.size and self.wstart[chunk[-1]] > bound:
                    break
            head = (np.concatenate(kept) if kept
                    else np.zeros(0, np.int64))
            if dropped:  # else the list is unchanged: no copy of it
                self._cand[s] = np.concatenate([head, cand[pos:]])
            else:
                self._cand[s] = cand
            parts.append(head)
        return np.concatenate(parts) if parts else np.zeros(0, np.int64)

    def advance(self, a: int) -> None:
        """Choose collect ``a``: it becomes its satellite's cursor."""
        s = int(self.sat[a])
        self.cursor[s] = a
        self._cand[s] = None
        self.chosen.append(int(a))

    def near(self, cand: NDArray[np.int64], lookahead: float
             ) -> NDArray[np.int64]:
        """The candidates starting within ``lookahead`` of the earliest
        (real time), in ``cand``'s order."""
        st = self.start[cand]
        return cand[st <= float(st.min()) + lookahead]
