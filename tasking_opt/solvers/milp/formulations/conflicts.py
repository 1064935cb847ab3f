"""Pairwise conflicts from the compact structure, without listing all pairs.

Two collects conflict when neither may follow the other. For ``b`` starting
no earlier than ``a`` only ``b`` after ``a`` is possible, and it is certain
once ``b`` starts ``H = settle + 180 / rate`` after ``a`` ends. So only the
pairs that start within ``end[a] + H`` need a test; each test is one
vectorised :meth:`~tasking_opt.engine.agility.Transitions.may_follow` call.
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from ....instance import Instance
from ....transitions import ranges

__all__ = ["OutOfTime", "candidate_pairs", "conflict_pairs"]

_CHUNK = 2_000_000  # candidate pairs per vectorised test


class OutOfTime(Exception):
    """:func:`conflict_pairs` passed its deadline (nothing is returned)."""


def _candidates(instance: Instance, idx: NDArray[np.int64]
                ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Time order of ``idx`` and, per position in it, how many later
    collects start within ``end + H`` (the pairs to test)."""
    # the chain clock: a fleet's collects of two satellites are then far
    # apart and in chain order, so they never make a pair (they never
    # conflict); the envelope's horizon bounds every satellite's
    start, end = instance.chain_start[idx], instance.chain_end[idx]
    order = np.lexsort((idx, start))  # time order, ties by index
    s_sorted = start[order]
    hi = np.searchsorted(
        s_sorted, end[order] + instance.slew.horizon, side="left"
    )
    pos = np.arange(order.shape[0])
    return order, np.maximum(hi - pos - 1, 0)


def candidate_pairs(instance: Instance) -> int:
    """How many pairs :func:`conflict_pairs` tests over the whole day: its
    time grows with this count (a sort and a search, milliseconds for
    10^5 collects), so callers can tell in advance whether it fits.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> candidate_pairs(chain_instance(3)) >= 0
    True
    """
    idx = np.arange(instance.num_collects, dtype=np.int64)
    return int(_candidates(instance, idx)[1].sum())


def conflict_pairs(
    instance: Instance,
    idx: NDArray[np.int64] | None = None,
    same_target: bool = False,
    deadline: float | None = None,
) -> NDArray[np.int64]:
    """Local pairs ``(a, b)`` of ``idx`` that cannot both be in a plan.

    Parameters
    ----------
    instance, idx
        The instance, and the sorted global indices of the collects whose
        pairs are listed (default: all).
    same_target
        Also list pairs of the same target (the target rows already forbid
        them, so by default they are left out).
    deadline
        A :func:`time.monotonic` value checked between chunks of
        candidate pairs (a fraction of a second each).

    Returns
    -------
    numpy.ndarray
        ``(P, 2)`` local indices, ``a`` the one starting first.

    Raises
    ------
    OutOfTime
        Past ``deadline`` before the last chunk was tested.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> conflict_pairs(chain_instance(3)).shape
    (0, 2)
    """
    c = instance.collects
    if idx is None:
        idx = np.arange(instance.num_collects, dtype=np.int64)
    order, counts = _candidates(instance, idx)
    pos = np.arange(order.shape[0])
    out: list[NDArray] = []
    cum = np.concatenate([[0], np.cumsum(counts)])
    i0 = 0
    m = order.shape[0]
    while i0 < m:
        if deadline is not None and time.monotonic() > deadline:
            raise OutOfTime(f"{i0} of {m} collects tested")
        i1 = int(np.searchsorted(cum, cum[i0] + _CHUNK, side="right")) - 1
        i1 = min(max(i1, i0 + 1), m)
        pa = np.repeat(pos[i0:i1], counts[i0:i1])
        pb = ranges(pos[i0:i1] + 1, counts[i0:i1])
        a, b = order[pa], order[pb]
        bad = ~instance.may_follow(idx[a], idx[b])
        if not same_target:
            bad &= c.target[idx[a]] != c.target[idx[b]]
        out.append(np.stack([a[bad], b[bad]], axis=1))
        i0 = i1
    if not out:
        return np.zeros((0, 2), dtype=np.int64)
    return np.concatenate(out).astype(np.int64)
