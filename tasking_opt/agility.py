"""Agility: the slew model and the exact compact transition structure.

Collect ``b`` may follow collect ``a`` iff

    b.start >= a.end + settle + angle(los_end[a], los_start[b]) / rate.

An explicit list of the pairs that may (or may not) follow each other grows
as the square of the number of collects (10^8 pairs on a 17,000-target day).
Two facts make a compact and exact structure possible:

* the slew angle is at most 180 deg, so after the *horizon*
  ``H = settle + 180 / rate`` every transition is possible; with collects
  grouped by window and windows sorted by start, the collects that start
  ``H`` after ``a`` ends form a suffix of the collect indices, stored as one
  integer ``far[a]``;
* with a slew rate above the fastest line-of-sight rotation (about 0.8 deg/s
  at 550 km against 1 deg/s), waiting never hurts, so within one window the
  collects that may follow ``a`` form a suffix of that window. For each
  collect ``a`` and each window with a collect below ``far[a]`` we store the
  first collect of that window that may follow ``a`` (CSR rows
  ``ptr``/``window``/``first``).

The structure *defines* the transition relation that planners and the scorer
use. Where the physics is not monotone within a window (a slew rate slower
than the line-of-sight rotation), :func:`build_transitions` keeps only the
suffix and reports how many physically possible transitions it dropped, so
plans stay physically feasible.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "SlewModel",
    "Transitions",
    "build_transitions",
    "physical_may_follow",
]

_PAIR_CHUNK = 4_000_000  # candidate pairs evaluated per numpy batch


@dataclass(frozen=True)
class SlewModel:
    """Rest-to-rest slew model of the spacecraft.

    Parameters
    ----------
    rate
        Slew rate, deg/s (> 0).
    settle
        Settle time after each slew, s (>= 0).
    """

    rate: float
    settle: float

    def __post_init__(self) -> None:
        from .exceptions import InvalidInstanceError

        if not (np.isfinite(self.rate) and self.rate > 0):
            raise InvalidInstanceError(
                "agility.slew_rate", f"must be > 0 deg/s, got {self.rate}"
            )
        if not (np.isfinite(self.settle) and self.settle >= 0):
            raise InvalidInstanceError(
                "agility.settle_time", f"must be >= 0 s, got {self.settle}"
            )

    @property
    def horizon(self) -> float:
        """Time after which every transition is possible, s."""
        return self.settle + 180.0 / self.rate

    def slew_time(self, los_a: ArrayLike, los_b: ArrayLike) -> NDArray:
        """Slew plus settle time between unit vectors (broadcasting), s."""
        dot = np.einsum(
            "...i,...i->...", np.asarray(los_a), np.asarray(los_b)
        )
        angle = np.degrees(np.arccos(np.clip(dot, -1.0, 1.0)))
        return self.settle + angle / self.rate


def physical_may_follow(
    slew: SlewModel,
    end_a: ArrayLike,
    los_end_a: ArrayLike,
    start_b: ArrayLike,
    los_start_b: ArrayLike,
) -> NDArray[np.bool_]:
    """The transition rule itself, evaluated pair by pair (broadcasting)."""
    need = np.asarray(end_a) + slew.slew_time(los_end_a, los_start_b)
    return np.asarray(start_b) >= need


@dataclass(frozen=True, eq=False)
class Transitions:
    """Exact compact representation of which collect may follow which.

    Parameters
    ----------
    far
        ``(n,)`` int: every collect with index ``>= far[a]`` may follow ``a``.
    ptr
        ``(n + 1,)`` int64 CSR row pointers into ``window`` and ``first``.
    window
        ``(nnz,)`` int: for row ``a``, windows (strictly increasing) holding a
        collect below ``far[a]`` that may follow ``a``.
    first
        ``(nnz,)`` int: the first collect (global index) of that window that
        may follow ``a``; every later collect of the window may too.
    window_ptr
        ``(num_windows + 1,)`` int64: collects of window ``w`` are
        ``window_ptr[w]:window_ptr[w + 1]``.
    """

    far: NDArray[np.int32]
    ptr: NDArray[np.int64]
    window: NDArray[np.int32]
    first: NDArray[np.int32]
    window_ptr: NDArray[np.int64]

    @property
    def num_collects(self) -> int:
        return int(self.far.shape[0])

    @property
    def num_entries(self) -> int:
        return int(self.window.shape[0])

    @cached_property
    def _row(self) -> NDArray[np.int64]:
        counts = np.diff(self.ptr)
        return np.repeat(np.arange(self.num_collects, dtype=np.int64), counts)

    @cached_property
    def _keys(self) -> NDArray[np.int64]:
        # Rows are in order and windows increase within a row, so this key is
        # globally sorted and one searchsorted answers many queries at once.
        nw = int(self.window_ptr.shape[0]) - 1
        return self._row * (nw + 1) + self.window.astype(np.int64)

    def may_follow(self, a: ArrayLike, b: ArrayLike) -> NDArray[np.bool_]:
        """Whether collect ``b`` may follow collect ``a`` (vectorised).

        Parameters
        ----------
        a, b
            Collect indices (broadcast against each other).

        Returns
        -------
        numpy.ndarray
            Boolean array of the broadcast shape.

        Examples
        --------
        >>> from tasking_opt.synthetic import chain_instance
        >>> inst = chain_instance(3)
        >>> bool(inst.transitions.may_follow(0, 1))
        True
        """
        a, b = np.broadcast_arrays(
            np.asarray(a, dtype=np.int64), np.asarray(b, dtype=np.int64)
        )
        shape = a.shape
        a, b = a.reshape(-1), b.reshape(-1)
        out = b >= self.far[a]
        near = ~out
        if near.any() and self.num_entries:
            aa, bb = a[near], b[near]
            wb = np.searchsorted(self.window_ptr, bb, side="right") - 1
            nw = int(self.window_ptr.shape[0]) - 1
            key = aa * (nw + 1) + wb
            pos = np.searchsorted(self._keys, key)
            pos_c = np.minimum(pos, self.num_entries - 1)
            hit = (pos < self.num_entries) & (self._keys[pos_c] == key)
            out[near] = hit & (bb >= self.first[pos_c])
        return out.reshape(shape)

    def successors(self, a: int) -> NDArray[np.int64]:
        """All collects that may follow collect ``a``, sorted.

        Examples
        --------
        >>> from tasking_opt.synthetic import chain_instance
        >>> chain_instance(3).transitions.successors(0).tolist()
        [1, 2]
        """
        lo, hi = int(self.ptr[a]), int(self.ptr[a + 1])
        far = int(self.far[a])
        parts = [
            np.arange(
                int(f),
                min(int(self.window_ptr[int(w) + 1]), far),
                dtype=np.int64,
            )
            for w, f in zip(
                self.window[lo:hi], self.first[lo:hi], strict=True
            )
        ]
        parts.append(np.arange(far, self.num_collects, dtype=np.int64))
        return np.concatenate(parts)

    def successor_ranges(self, a: int) -> list[tuple[int, int]]:
        """Successors of ``a`` as half-open index ranges ``[lo, hi)``."""
        lo, hi = int(self.ptr[a]), int(self.ptr[a + 1])
        far = int(self.far[a])
        out = [
            (int(f), min(int(self.window_ptr[int(w) + 1]), far))
            for w, f in zip(
                self.window[lo:hi], self.first[lo:hi], strict=True
            )
        ]
        if far < self.num_collects:
            out.append((far, self.num_collects))
        return out

    def num_successors(self) -> NDArray[np.int64]:
        """Number of successors of every collect."""
        ends = np.minimum(
            self.window_ptr[self.window.astype(np.int64) + 1],
            self.far[self._row],
        )
        near = np.zeros(self.num_collects, dtype=np.int64)
        np.add.at(near, self._row, ends - self.first)
        return near + (self.num_collects - self.far.astype(np.int64))


def _window_ptr(collect_window: NDArray, num_windows: int) -> NDArray:
    counts = np.bincount(collect_window, minlength=num_windows)
    return np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)


def build_transitions(
    collect_window: ArrayLike,
    start: ArrayLike,
    end: ArrayLike,
    los_start: ArrayLike,
    los_end: ArrayLike,
    slew: SlewModel,
    num_windows: int | None = None,
) -> tuple[Transitions, int]:
    """Build the exact compact transition structure of a set of collects.

    Parameters
    ----------
    collect_window
        ``(n,)`` window of each collect, nondecreasing (collects grouped by
        window), start times increasing within a window.
    start, end
        ``(n,)`` collect start and end, s since epoch.
    los_start, los_end
        ``(n, 3)`` unit line-of-sight vectors at start and end (one inertial
        frame).
    slew
        The slew model.
    num_windows
        Number of windows (default: ``max(collect_window) + 1``).

    Returns
    -------
    transitions
        The structure.
    dropped
        Physically possible transitions left out because they precede an
        impossible one in the same window (0 when waiting never hurts).
    """
    cw = np.asarray(collect_window, dtype=np.int64)
    start = np.asarray(start, dtype=np.float64)
    end = np.asarray(end, dtype=np.float64)
    ls = np.asarray(los_start, dtype=np.float64)
    le = np.asarray(los_end, dtype=np.float64)
    n = cw.shape[0]
    nw = int(cw.max()) + 1 if num_windows is None and n else num_windows or 0
    wptr = _window_ptr(cw, nw)
    if n == 0:
        empty = np.zeros(0, dtype=np.int32)
        return (
            Transitions(
                empty, np.zeros(1, np.int64), empty, empty.copy(), wptr
            ),
            0,
        )

    # far[a]: first index c with min(start[c:]) >= end[a] + H.
    sufmin = np.minimum.accumulate(start[::-1])[::-1]
    far = np.searchsorted(sufmin, end + slew.horizon, side="left")

    # lo[a]: first collect of the first window whose last collect starts
    # at or after end[a]; earlier windows hold no possible successor.
    nonempty = np.flatnonzero(np.diff(wptr) > 0)
    last_start = start[wptr[nonempty + 1] - 1]
    prefmax = np.maximum.accumulate(last_start)
    wlo = np.searchsorted(prefmax, end, side="left")
    lo = np.where(
        wlo < nonempty.shape[0],
        wptr[nonempty[np.minimum(wlo, nonempty.shape[0] - 1)]],
        n,
    )
    lo = np.minimum(lo, far)
    counts = far - lo

    none = np.zeros(0, dtype=np.int32)
    rows_w: list[NDArray] = [none]
    rows_a: list[NDArray] = [none]
    rows_f: list[NDArray] = [none]
    dropped = 0
    cum = np.concatenate([[0], np.cumsum(counts)])
    a0 = 0
    while a0 < n:
        a1 = int(np.searchsorted(cum, cum[a0] + _PAIR_CHUNK, side="right"))
        a1 = max(a1 - 1, a0 + 1)
        aa = np.repeat(np.arange(a0, a1), counts[a0:a1])
        if aa.size:
            offs = np.arange(aa.size) - np.repeat(
                cum[a0:a1] - cum[a0], counts[a0:a1]
            )
            bb = lo[aa] + offs
            ok = physical_may_follow(slew, end[aa], le[aa], start[bb], ls[bb])
            wb = cw[bb]
            # group boundaries of (a, window(b)); pairs are sorted by a, b
            brk = np.flatnonzero(
                (np.diff(aa) != 0) | (np.diff(wb) != 0)
            ) + 1
            gs = np.concatenate([[0], brk])
            last_bad = np.maximum.reduceat(np.where(ok, -1, bb), gs)
            ga, gw = aa[gs], wb[gs]
            f = np.maximum(last_bad + 1, wptr[gw])
            limit = np.minimum(wptr[gw + 1], far[ga])
            keep = f < limit
            # dropped: possible transitions below the suffix start
            fe = np.repeat(f, np.diff(np.concatenate([gs, [aa.size]])))
            dropped += int(np.count_nonzero(ok & (bb < fe)))
            # int32 while accumulating: on a dense day the entries run to
            # 10^8, and three int64 lists would need 24 bytes each
            rows_a.append(ga[keep].astype(np.int32))
            rows_w.append(gw[keep].astype(np.int32))
            rows_f.append(f[keep].astype(np.int32))
        a0 = a1

    ra = np.concatenate(rows_a)
    ptr = np.concatenate(
        [[0], np.cumsum(np.bincount(ra, minlength=n))]
    ).astype(np.int64)
    trans = Transitions(
        far=far.astype(np.int32),
        ptr=ptr,
        window=np.concatenate(rows_w),
        first=np.concatenate(rows_f),
        window_ptr=wptr,
    )
    return trans, dropped
