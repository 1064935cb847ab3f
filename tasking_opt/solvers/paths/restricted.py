"""The transition structure restricted to a subset of collects.

Decomposition methods solve models over part of the collects (a time block,
or the collects that fit between two fixed ones). Every formulation is built
on a sorted array ``idx`` of global collect indices; this module maps the
compact structure of :mod:`tasking_opt.engine.agility` onto local indices
``0..len(idx)-1`` without ever listing pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...instance import Instance
from ...transitions import ranges

__all__ = ["LocalStructure", "local_structure", "ranges"]


@dataclass(frozen=True)
class LocalStructure:
    """Transitions among ``idx`` (sorted global collect indices).

    Attributes
    ----------
    idx
        ``(m,)`` global index of each local collect.
    far
        ``(m,)`` local: every local collect ``>= far[a]`` may follow ``a``.
    entry_from, entry_to
        ``(E,)`` local: every local collect of ``entry_to``'s window from
        ``entry_to`` on may follow ``entry_from``; only entries with
        ``entry_to < far[entry_from]`` are kept (the rest add nothing),
        and none into a window of the collect's own target.
    last_in_window
        ``(m,)`` bool: the next local collect is in another window.
    target
        ``(m,)`` target of each local collect.
    max_per_target
        Collects a plan may hold of one target (1: the paper's problem;
        more: backups, at most one collect per window).
    window
        ``(m,)`` window of each local collect.
    """

    idx: NDArray[np.int64]
    far: NDArray[np.int64]
    entry_from: NDArray[np.int64]
    entry_to: NDArray[np.int64]
    last_in_window: NDArray[np.bool_]
    target: NDArray[np.int64]
    max_per_target: int = 1
    window: NDArray[np.int64] | None = None

    @property
    def size(self) -> int:
        return int(self.idx.shape[0])


def local_structure(
    instance: Instance, idx: NDArray | None = None, max_per_target: int = 1,
) -> LocalStructure:
    """Restrict the instance's transitions to the collects ``idx``.

    Parameters
    ----------
    instance
        The instance.
    idx
        Sorted, unique global collect indices (default: all collects).
    max_per_target
        Collects a plan may hold of one target; above 1 the entries into
        other windows of a collect's own target are kept (backups).

    Returns
    -------
    LocalStructure
        Exact: local ``b`` may follow local ``a`` iff global ``idx[b]`` may
        follow global ``idx[a]``.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> inst = chain_instance(3)
    >>> ls = local_structure(inst, np.array([0, 2]))
    >>> ls.size, ls.far.tolist(), ls.entry_to.tolist()
    (2, [2, 2], [1])
    """
    tr = instance.transitions
    n = instance.num_collects
    idx = (
        np.arange(n, dtype=np.int64)
        if idx is None
        else np.asarray(idx, dtype=np.int64)
    )
    m = idx.shape[0]
    win = instance.collects.window.astype(np.int64)
    far = np.searchsorted(idx, tr.far[idx].astype(np.int64), side="left")

    counts = tr.ptr[idx + 1] - tr.ptr[idx]
    e = ranges(tr.ptr[idx], counts)
    src = np.repeat(np.arange(m, dtype=np.int64), counts)
    to = np.searchsorted(idx, tr.first[e].astype(np.int64), side="left")
    to_c = np.minimum(to, max(m - 1, 0))
    ok = (to < m) & (win[idx[to_c]] == tr.window[e]) & (to < far[src])
    # An entry into a window of the collect's own target can never be used
    # by a feasible plan (one collect per target), but it lets a relaxed
    # path take a whole window collect after collect, 10 s apart with no
    # slew: dropping it is exact and removes the main weakness of the LP.
    if max_per_target > 1:
        # backups: another window of the same target is a real move, one
        # collect per window stays the rule
        ok &= win[idx[to_c]] != win[idx[src]]
    else:
        tgt = instance.collects.target
        ok &= tgt[idx[to_c]] != tgt[idx[src]]
    lw = np.ones(m, dtype=bool)
    if m > 1:
        lw[:-1] = win[idx[1:]] != win[idx[:-1]]
    return LocalStructure(
        idx=idx,
        far=far,
        entry_from=src[ok],
        entry_to=to[ok],
        last_in_window=lw,
        target=instance.collects.target[idx].astype(np.int64),
        max_per_target=int(max_per_target),
        window=win[idx],
    )
