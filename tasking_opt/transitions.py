"""The transition relation: which collect may follow which.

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

This module holds the stored structure (:class:`Transitions`) and the slew
model it was built for (:class:`SlewModel`); the engine builds it
(:func:`tasking_opt.engine.agility.build_transitions`). The structure
*defines* the transition relation that planners and the scorer use.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import InvalidInstanceError

__all__ = [
    "SlewModel",
    "Transitions",
    "concatenate",
    "follows",
    "ranges",
    "window_ptr",
]


@numba.njit(cache=True, nogil=True)
def follows(x, y, far, ptr, window, first, window_of):  # pragma: no cover
    """Collect ``y`` may follow collect ``x`` (compiled, one pair): in the
    suffix ``>= far[x]``, or at or past the first collect of its window in
    ``x``'s row (binary search there). The arrays are those of a
    :class:`Transitions`; compiled planners call it directly."""
    if y >= far[x]:
        return True
    wb = window_of[y]
    lo = ptr[x]
    end = ptr[x + 1]
    hi = end
    while lo < hi:
        mid = (lo + hi) >> 1
        if window[mid] < wb:
            lo = mid + 1
        else:
            hi = mid
    return lo < end and window[lo] == wb and y >= first[lo]


@numba.njit(cache=True, nogil=True)
def _may_follow(a, b, far, ptr, window, first, window_of):  # pragma: no cover
    """:func:`follows` pair by pair. Compiled: the planners ask millions
    of small questions, where numpy's per-call overhead dominates. The
    rule is written out here: a call of :func:`follows` per pair makes
    this loop two to three times slower."""
    out = np.empty(a.shape[0], dtype=np.bool_)
    for i in range(a.shape[0]):
        x = a[i]
        y = b[i]
        if y >= far[x]:
            out[i] = True
            continue
        wb = window_of[y]
        lo = ptr[x]
        end = ptr[x + 1]
        hi = end
        while lo < hi:
            mid = (lo + hi) >> 1
            if window[mid] < wb:
                lo = mid + 1
            else:
                hi = mid
        out[i] = lo < end and window[lo] == wb and y >= first[lo]
    return out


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
        >>> from tasking_opt.engine.synthetic import chain_instance
        >>> inst = chain_instance(3)
        >>> bool(inst.transitions.may_follow(0, 1))
        True
        """
        a = np.asarray(a, dtype=np.int64)
        b = np.asarray(b, dtype=np.int64)
        if a.shape != b.shape:
            # copies: the compiled kernel wants plain writeable arrays
            a, b = (np.array(x) for x in np.broadcast_arrays(a, b))
        shape = a.shape
        out = _may_follow(
            np.ascontiguousarray(a).reshape(-1),
            np.ascontiguousarray(b).reshape(-1),
            self.far, self.ptr, self.window, self.first, self.window_of,
        )
        return out.reshape(shape)

    @cached_property
    def window_of(self) -> NDArray[np.int32]:
        """``(n,)`` the window of each collect (from ``window_ptr``)."""
        wptr = self.window_ptr
        return np.repeat(np.arange(wptr.shape[0] - 1, dtype=np.int32),
                         np.diff(wptr))

    def successors(self, a: int) -> NDArray[np.int64]:
        """All collects that may follow collect ``a``, sorted.

        Examples
        --------
        >>> from tasking_opt.engine.synthetic import chain_instance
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
        n = self.num_collects
        near = np.zeros(n, dtype=np.float64)
        e = self.num_entries
        step = 1 << 20
        for lo in range(0, e, step):
            hi = min(lo + step, e)
            row = np.searchsorted(self.ptr, np.arange(lo, hi),
                                  side="right") - 1
            w = self.window[lo:hi].astype(np.int64)
            ends = np.minimum(self.window_ptr[w + 1], self.far[row])
            near += np.bincount(row, weights=ends - self.first[lo:hi],
                                minlength=n)
        return near.astype(np.int64) + (n - self.far.astype(np.int64))


def concatenate(parts: Sequence[Transitions]) -> Transitions:
    """The structure of several satellites, one block after another.

    Block ``s`` holds the collects and windows of ``parts[s]``, shifted by
    the sizes of the blocks before it. Rows keep their entries inside their
    own block and ``far`` at most the block's end, so every collect of a
    later block may follow every collect of an earlier one and none the
    other way: a fleet plan is one chain through the blocks in order
    (docs/fleets.md).

    Parameters
    ----------
    parts
        One structure per satellite, each over its own collects and windows
        numbered from 0.

    Returns
    -------
    Transitions
        The fleet's structure.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> t = chain_instance(2).transitions
    >>> both = concatenate([t, t])
    >>> both.far.tolist(), both.successors(1).tolist()
    ([2, 2, 4, 4], [2, 3])
    >>> bool(both.may_follow(2, 1))
    False
    """
    if not parts:
        raise ValueError("concatenate needs at least one structure")
    n = np.cumsum([0] + [p.num_collects for p in parts])
    nw = np.cumsum([0] + [p.window_ptr.shape[0] - 1 for p in parts])
    e = np.cumsum([0] + [p.num_entries for p in parts])

    def cat(get: Any, dtype: Any, shift: NDArray) -> NDArray:
        out = np.concatenate(
            [np.asarray(get(p), dtype=np.int64) + shift[i]
             for i, p in enumerate(parts)]).astype(dtype)
        out.setflags(write=False)
        return out

    ptr = np.append(cat(lambda p: p.ptr[:-1], np.int64, e), e[-1])
    wptr = np.append(cat(lambda p: p.window_ptr[:-1], np.int64, n), n[-1])
    for arr in (ptr, wptr):
        arr.setflags(write=False)
    return Transitions(
        far=cat(lambda p: p.far, np.int32, n), ptr=ptr,
        window=cat(lambda p: p.window, np.int32, nw),
        first=cat(lambda p: p.first, np.int32, n), window_ptr=wptr)


def window_ptr(collect_window: NDArray, num_windows: int) -> NDArray:
    """CSR pointers of the collects of each window (collects grouped by
    window): window ``w`` holds ``window_ptr[w]:window_ptr[w + 1]``.

    Examples
    --------
    >>> window_ptr(np.array([0, 0, 2]), 3).tolist()
    [0, 2, 2, 3]
    """
    counts = np.bincount(collect_window, minlength=num_windows)
    return np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)


def ranges(starts: ArrayLike, counts: ArrayLike) -> NDArray[np.int64]:
    """Concatenation of ``arange(s, s + k)`` for each pair (vectorised).

    Examples
    --------
    >>> ranges([5, 0], [2, 3]).tolist()
    [5, 6, 0, 1, 2]
    """
    starts = np.asarray(starts, dtype=np.int64)
    counts = np.asarray(counts, dtype=np.int64)
    total = int(counts.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    shift = np.repeat(starts - (np.cumsum(counts) - counts), counts)
    return shift + np.arange(total, dtype=np.int64)
