"""The state every decomposition shares: a :class:`Day`.

Rolling horizon (:mod:`.rolling`), window LNS (:mod:`.lns`) and target
moves (:mod:`.target_moves`) all free a part of the day, collect the
candidates that fit between the fixed collects around it, and solve one
small MILP over them. A :class:`Day` holds what they need for that: the
collect weights, the collects in start order, the collects a subproblem may
use, and the HiGHS settings of the subproblems.
"""

from __future__ import annotations

import logging
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from ....instance import Instance
from ....plan import Plan
from ...base import collect_weights, target_best
from ..backends.select import pick_engine, solve_model
from ..formulations.build import build
from ..options import HighsSettings

__all__ = ["MAX_SUB_COLLECTS", "MIN_BLOCK_S", "NO_TIME_S", "SUB_COLLECTS", "Day"]

log = logging.getLogger("tasking_opt")

#: Subproblems aim at this many collects: a few orbits' worth of
#: trade-offs, small enough that the strong LP solves in seconds.
SUB_COLLECTS = 4_000
#: Shortest block, s: over dense polar passes only a block of a few
#: seconds holds about :data:`SUB_COLLECTS` collects.
MIN_BLOCK_S = 1.0
#: A subproblem with more candidates is not built (its model alone would
#: take minutes): the warm start is kept there.
MAX_SUB_COLLECTS = 3 * SUB_COLLECTS
#: A subproblem given no more than this many seconds (its caller's clock
#: has run out) is not built: the warm start stands.
NO_TIME_S = 0.05


def _time_span(instance: Instance) -> float:
    """Seconds between the first and the last collect start, summed over
    the satellites (the chain clock's gaps between satellites hold no
    collects, so they do not thin the density)."""
    st, ptr = instance.collects.start, instance.satellite_collect_ptr
    return sum(float(st[lo:hi].max() - st[lo:hi].min())
               for lo, hi in zip(ptr[:-1], ptr[1:], strict=True) if hi > lo)


class Day:
    """One day seen by the decompositions: weights, start order, limits.

    Parameters
    ----------
    instance
        The instance.
    kind
        Objective: ``"nominal"``, ``"expected"`` or ``"scenario"``.
    formulation
        Model of the subproblems (:func:`~..formulations.build.build`);
        :meth:`solve_sub` may be given another one per call.
    highs
        Gap, threads, seed and presolve of the subproblem MILPs (they run
        quietly whatever ``highs.verbose`` says).
    allowed
        ``(num_collects,)`` bool: the collects subproblems may use
        (lagrangian-fixing: the survivors); None for all.
    engine
        Engine of the subproblem MILPs: ``"highs"``, ``"cpsat"`` or
        ``"auto"`` (:func:`~..backends.select.pick_engine`; windows carry
        no conflict count, so HiGHS).

    Attributes
    ----------
    w, wmax
        Objective weight of each collect, best weight of each target.
    order, s_sorted
        Collects by start time, and their start times.
    subsolves
        How many subproblem MILPs were solved.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> day = Day(chain_instance(3), "nominal", "clique", HighsSettings())
    >>> day.solve_sub(np.arange(3), np.zeros(0, dtype=np.int64), 10.0)
    array([0, 1, 2])
    >>> day.subsolves
    1
    """

    def __init__(
        self, instance: Instance, kind: str, formulation: str,
        highs: HighsSettings, allowed: NDArray[np.bool_] | None = None,
        engine: str = "highs",
    ) -> None:
        self.inst = instance
        self.engine = engine
        self.allowed = allowed
        self.kind = kind
        self.formulation = formulation
        self.highs = highs
        self.w = collect_weights(instance, kind)
        self.wmax = target_best(instance.collects.target, self.w,
                                instance.num_targets)
        # the chain clock (time for one satellite): rolling and LNS time
        # windows are then windows of one satellite's day, in chain order
        self.start = instance.chain_start
        self.order = instance.by_start
        self.s_sorted = self.start[self.order]
        self.span = _time_span(instance)
        self.subsolves = 0

    def candidates(
        self, t0: float, t1: float, taken: NDArray[np.bool_],
        prev: int, nxt: int,
    ) -> NDArray[np.int64]:
        """Sorted collects starting in ``[t0, t1)`` that image a target not
        ``taken``, may follow ``prev`` and precede ``nxt`` (-1: none)."""
        lo, hi = np.searchsorted(self.s_sorted, [t0, t1], side="left")
        idx = np.sort(self.order[lo:hi]).astype(np.int64)
        idx = idx[~taken[self.inst.collects.target[idx]]]
        if self.allowed is not None:
            idx = idx[self.allowed[idx]]
        if prev >= 0 and idx.size:
            idx = idx[self.inst.may_follow(prev, idx)]
        if nxt >= 0 and idx.size:
            idx = idx[self.inst.may_follow(idx, nxt)]
        return idx

    def solve_sub(
        self, idx: NDArray[np.int64], warm: NDArray[np.int64],
        time_limit: float, formulation: str | None = None,
    ) -> NDArray[np.int64]:
        """Best chain over the collects ``idx`` found in ``time_limit`` s.

        ``warm`` (a chain over ``idx``) is the MILP's start and the floor:
        the result is never worth less. ``formulation`` defaults to the
        day's. Returns global collect indices in time order.
        """
        if idx.size == 0:
            return np.zeros(0, dtype=np.int64)
        if time_limit <= NO_TIME_S:
            return warm  # the caller's clock has run out
        if idx.size > MAX_SUB_COLLECTS:
            log.info("subproblem: %d candidates, above %d: warm start kept",
                     idx.size, MAX_SUB_COLLECTS)
            return warm
        b = build(self.inst, formulation or self.formulation, self.kind, idx)
        ws = b.warm_start(Plan(warm))
        limit = max(time_limit, 0.5)
        engine = pick_engine(self.engine, int(idx.size), None)
        out = solve_model(engine, b.model, replace(self.highs, verbose=False),
                          limit, ws)
        self.subsolves += 1
        if out.runtime > limit + 5.0:
            log.info("subproblem: %s ran %.1f s for a %.1f-s limit "
                     "(%d collects, %d nonzeros, %s)", engine, out.runtime,
                     limit, idx.size, out.details.get("nonzeros", -1),
                     out.details.get("highs_status", "?"))
        if out.values is None:
            return warm
        got = b.plan(out.values).collects
        return got if self.w[got].sum() >= self.w[warm].sum() else warm

    def block_length(self, block: float,
                     collects: int = SUB_COLLECTS) -> float:
        """``block``, shortened (to no less than 60 s) so that an average
        block holds at most ``collects`` collects."""
        span = self.span + 1.0
        count = (self.inst.num_collects if self.allowed is None
                 else int(self.allowed.sum()))
        density = max(count, 1) / span
        return max(min(block, collects / density), 60.0)

    def local_length(self, t: float, length: float,
                     collects: int = SUB_COLLECTS) -> float:
        """Block length from ``t``: ``length``, shortened (to no less than
        :data:`MIN_BLOCK_S`) so that the block holds at most ``collects``
        collects (dense polar passes get short blocks)."""
        lo = int(np.searchsorted(self.s_sorted, t, side="left"))
        k = lo + collects
        if k >= self.s_sorted.shape[0]:
            return length
        return max(min(length, float(self.s_sorted[k]) - t), MIN_BLOCK_S)
