"""Rolling horizon: plan the day block by block.

In each block ``[T, T + block)`` one MILP chooses among the collects that
start before ``T + block + overlap``, image a target not yet taken and may
follow the last committed collect; what starts before ``T + block`` is
committed. The transition relation is transitive, so the committed pieces
form one chain: the plan is feasible by construction.
"""

from __future__ import annotations

import logging

import numpy as np
from numpy.typing import NDArray

from ...base import Timer
from .day import Day

__all__ = ["rolling_horizon"]

log = logging.getLogger("tasking_opt")


def _warm_inside(plan: NDArray, idx: NDArray, tgt: NDArray) -> NDArray:
    """Plan collects that are in ``idx``, one per target, in order."""
    keep = plan[np.isin(plan, idx)]
    _, first = np.unique(tgt[keep], return_index=True)
    return keep[np.sort(first)]


def _rest_of(
    day: Day, init: NDArray[np.int64], last: int, taken: NDArray[np.bool_]
) -> NDArray[np.int64]:
    """The collects of chain ``init`` that may follow ``last`` and image a
    target not yet taken, in order (a chain that may follow ``last``)."""
    inst = day.inst
    rest = np.asarray(init, dtype=np.int64)
    if last >= 0 and rest.size:
        rest = rest[day.start[rest] > day.start[last]]
        ok = inst.may_follow(last, rest)
        # from the first follower on: later collects follow it, hence last
        first = int(np.argmax(ok)) if ok.any() else rest.size
        rest = rest[first:]
    return rest[~taken[inst.collects.target[rest]]]


def rolling_horizon(
    day: Day, init: NDArray[np.int64], block: float, overlap: float,
    timer: Timer, budget: float,
) -> NDArray[np.int64]:
    """Plan block by block, committing each block's first part.

    Parameters
    ----------
    day
        The day; its formulation is the blocks' model.
    init
        Warm-start chain: each block's MILP starts from its part, and it
        finishes the day once ``budget`` s are spent.
    block, overlap
        Block length and look-ahead past it, s (blocks are shortened so
        that one holds about :data:`~.day.SUB_COLLECTS` collects).
    timer, budget
        Stop solving blocks ``budget`` s after the call (or when the
        timer's limit is reached).

    Returns
    -------
    numpy.ndarray
        The plan (never worth less than ``init``).
    """
    inst = day.inst
    tgt = inst.collects.target
    taken = np.zeros(inst.num_targets, dtype=bool)
    plan: list[NDArray] = []
    last = -1
    # blocks of the chain clock (day.start): for a fleet, blocks of one
    # satellite's day, the satellites one after another
    t = float(day.s_sorted[0])
    t_end = float(day.s_sorted[-1])
    length = day.block_length(block)
    ahead = min(overlap, length)
    stop = timer.elapsed + budget
    while t <= t_end:
        if timer.elapsed >= stop or timer.expired():
            # a sub-chain of a chain is a chain (the relation is
            # transitive): the warm start's rest keeps the plan whole
            rest = _rest_of(day, init, last, taken)
            if rest.size:
                plan.append(rest)
            log.info("rolling: budget spent at %.0f s of the day; the "
                     "warm start fills the rest (%d collects)", t, rest.size)
            break
        lt = day.local_length(t, length)
        idx = day.candidates(t, t + lt + min(ahead, lt), taken, last, -1)
        warm = _warm_inside(init, idx, tgt)
        blocks_left = max(1.0, (t_end - t) / length)
        share = max((stop - timer.elapsed) / blocks_left, 0.5)
        got = day.solve_sub(idx, warm, share)
        log.info("rolling: block at %.0f s, %d candidates, %d taken",
                 t, idx.size, got.size)
        commit = got[day.start[got] < t + lt]
        if commit.size:
            plan.append(commit)
            taken[tgt[commit]] = True
            last = int(commit[-1])
        t += lt
    out = np.concatenate(plan) if plan else np.zeros(0, dtype=np.int64)
    return out if day.w[out].sum() >= day.w[init].sum() else init
