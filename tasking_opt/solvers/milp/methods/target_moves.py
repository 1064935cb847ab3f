"""Target LNS: move a target to a better pass, or put a left-out one in.

Time-window LNS cannot move a target from one pass to another hours later:
the target is taken outside the window. Here each neighbourhood of a target
imaged below its best weight is *two* time regions, around its planned
collect and around one window of its better collects; both are freed
together and re-solved as one MILP. The candidates of each region fit
between that region's fixed neighbours, so the splice keeps the plan
feasible by transitivity (and the shared scorer checks it). A target left
out gets one region, around its better collects.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ....evaluate import is_feasible
from ....plan import Plan
from ...base import Timer
from ...paths.values import meets
from .day import Day

__all__ = ["target_lns", "target_lns_pass"]

#: Windows of a target's better collects tried per target.
BEST_WINDOWS = 3
#: Blocked move: planned targets next to the window that may go to another
#: pass, and how many of their other windows are freed.
MAX_BLOCKERS = 6
BLOCKER_WINDOWS = 2
#: A pass stops after this many fruitless neighbourhoods in a row (dense
#: days give no move at all).
MAX_FAILS = 20


def target_lns(
    day: Day, plan: NDArray[np.int64], timer: Timer, until: float,
    sizes: tuple[int, ...] = (600, 1500, 3000, 6000),
    sub_time: float = 5.0, focus: NDArray[np.bool_] | None = None,
    chain: bool = True, stop_at: float = math.inf,
) -> tuple[NDArray[np.int64], int]:
    """Passes of :func:`target_lns_pass` with growing regions.

    One pass per region size in ``sizes`` (collects); stops once no
    ``focus`` target is below its best, the plan's weight reaches
    ``stop_at`` (a known bound) or ``timer.elapsed >= until``.

    Returns
    -------
    plan, improved
        The best plan and how many neighbourhoods improved it.
    """
    improved = 0
    for size in sizes:
        if timer.elapsed >= until:
            break
        plan, k = target_lns_pass(day, plan, timer, until, size, sub_time,
                                  focus, chain, stop_at)
        improved += k
        if (_short_targets(day, plan, focus).size == 0
                or _reached(day, plan, stop_at)):
            break
    return plan, improved


def _reached(day: Day, plan: NDArray[np.int64], stop_at: float) -> bool:
    """The plan's weight is within the value tolerance of ``stop_at``."""
    return meets(day.w[plan].sum(), stop_at)


def _short_targets(
    day: Day, plan: NDArray[np.int64], focus: NDArray[np.bool_] | None,
) -> NDArray[np.int64]:
    """Targets (of ``focus``) planned below their best weight or not at all
    though they have a collect of positive weight, worst shortfall first."""
    tgt = day.inst.collects.target
    nt = day.inst.num_targets
    got = np.zeros(nt)
    got[tgt[plan]] = day.w[plan]
    short = day.wmax - got
    bad = short > 1e-9
    if day.allowed is not None:
        # a target none of whose collects survived cannot move
        reach = np.zeros(nt, dtype=bool)
        reach[tgt[day.allowed]] = True
        bad &= reach
    if focus is not None:
        bad &= focus
    t = np.flatnonzero(bad)
    # worst shortfall first; ties by target (deterministic)
    return t[np.lexsort((t, -short[t]))]


@dataclass(frozen=True)
class _Pass:
    """The settings of one pass: its clock and its neighbourhoods."""

    timer: Timer
    until: float
    radius: float  # half a region's span, s
    gap: float  # regions closer than this are merged
    sub_time: float
    chain: bool

    def time_for_one(self) -> bool:
        return self.until - self.timer.elapsed >= 0.5 * self.sub_time

    def limit(self) -> float:
        return min(self.until - self.timer.elapsed, self.sub_time)


def target_lns_pass(
    day: Day, plan: NDArray[np.int64], timer: Timer, until: float,
    region_collects: int = 600, sub_time: float = 5.0,
    focus: NDArray[np.bool_] | None = None, chain: bool = True,
    stop_at: float = math.inf,
) -> tuple[NDArray[np.int64], int]:
    """One neighbourhood per target below its best, worst first.

    Parameters
    ----------
    day
        Shared state (weights, allowed collects, subproblem solver).
    plan
        Feasible plan in time order.
    timer, until
        Stop when ``timer.elapsed >= until``.
    region_collects
        About this many collects per region.
    sub_time
        Time limit of each neighbourhood's MILP, s.
    focus
        ``(num_targets,)`` bool: only these targets are moved or put in
        (default all).
    chain
        When a neighbourhood fails, try it once more with the other
        windows of the targets planned next to it freed too: room made by
        moving a neighbour to another pass.
    stop_at
        Stop once the plan's weight reaches it (a known bound).

    Returns
    -------
    plan, improved
        The best plan and how many neighbourhoods improved it.
    """
    inst = day.inst
    span = day.span + 1.0
    ps = _Pass(timer, until,
               0.5 * region_collects * span / max(inst.num_collects, 1),
               2.0 * inst.slew.horizon, sub_time, chain)
    improved = 0
    fails = 0
    for t in _short_targets(day, plan, focus):
        # no neighbourhood that cannot finish: HiGHS's presolve of a big
        # pairwise model does not stop at its time limit
        if not ps.time_for_one() or fails >= MAX_FAILS:
            break
        found = _better_collects(day, plan, int(t))
        if found is None:
            continue
        new = _move_target(day, plan, *found, ps)
        if new is None:
            fails += 1
            continue
        plan = new
        improved += 1
        fails = 0
        if _reached(day, plan, stop_at):
            break
    return plan, improved


def _better_collects(
    day: Day, plan: NDArray[np.int64], t: int,
) -> tuple[int, NDArray[np.int64]] | None:
    """Target ``t``'s planned collect (-1: none) and its collects of higher
    weight the day allows; None if it has none (or is already at best)."""
    tgt = day.inst.collects.target
    w = day.w
    mine = plan[tgt[plan] == t]
    if mine.size and w[mine[0]] >= day.wmax[t] - 1e-9:
        return None  # brought to its best by an earlier neighbourhood
    a = int(mine[0]) if mine.size else -1
    have = w[a] if a >= 0 else 0.0
    better = np.flatnonzero((tgt == t) & (w > have + 1e-9))
    if day.allowed is not None:
        better = better[day.allowed[better]]
    return (a, better) if better.size else None


def _move_target(
    day: Day, plan: NDArray[np.int64], a: int, better: NDArray[np.int64],
    ps: _Pass,
) -> NDArray[np.int64] | None:
    """Move a target from its collect ``a`` to one of ``better``: one
    neighbourhood per window of better collects, the window with the best
    collect first (a region spanning several passes would be huge); the
    improved plan or None."""
    r = ps.radius
    for b in _by_window_best_first(day, better)[:BEST_WINDOWS]:
        if not ps.time_for_one():
            break
        regs = [(float(day.start[b].min()) - r,
                 float(day.start[b].max()) + r)]
        if a >= 0:
            regs.append((float(day.start[a]) - r, float(day.start[a]) + r))
        new = _move_into(day, plan, regs, ps.gap, ps.limit())
        if new is None and ps.chain:
            regs += _blockers_elsewhere(day, plan, b, r)
            new = _move_into(day, plan, regs, ps.gap, ps.limit())
        if new is not None:
            return new
    return None


def _by_window_best_first(
    day: Day, idx: NDArray[np.int64],
) -> list[NDArray[np.int64]]:
    """Collects ``idx`` grouped by window, the window holding the highest
    weight first (ties: lower window id)."""
    uw, inv = np.unique(day.inst.collects.window[idx], return_inverse=True)
    top = np.full(uw.size, -np.inf)
    np.maximum.at(top, inv, day.w[idx])
    return [idx[inv == j] for j in np.lexsort((uw, -top))]


def _blockers_elsewhere(
    day: Day, plan: NDArray[np.int64], b: NDArray[np.int64], r: float,
) -> list[tuple[float, float]]:
    """Regions around the other windows of the targets planned next to
    collects ``b`` (within a slew horizon), so that one MILP can move such
    a target to another pass and make room at ``b``.

    Each such target gets its :data:`BLOCKER_WINDOWS` windows of highest
    weight besides the planned one, each a region of half the radius ``r``.
    """
    inst = day.inst
    c = inst.collects
    h = inst.slew.horizon
    s = day.start[plan]
    near = plan[(s >= float(day.start[b].min()) - h)
                & (s <= float(inst.chain_end[b].max()) + h)]
    regs: list[tuple[float, float]] = []
    for p in near[:MAX_BLOCKERS]:
        u = c.target[p]
        alt = np.flatnonzero((c.target == u) & (c.window != c.window[p])
                             & (day.w > 0))
        if day.allowed is not None:
            alt = alt[day.allowed[alt]]
        if alt.size == 0:
            continue
        for grp in _by_window_best_first(day, alt)[:BLOCKER_WINDOWS]:
            st = day.start[grp]
            regs.append((float(st.min()) - 0.5 * r, float(st.max()) + 0.5 * r))
    return regs


def merged_regions(regs: list[tuple[float, float]],
                   gap: float) -> list[tuple[float, float]]:
    """Sorted regions, those closer than ``gap`` merged into one: the
    candidates of each region fit between that region's fixed neighbours,
    and regions ``gap`` apart cannot conflict with each other.

    Examples
    --------
    >>> merged_regions([(50.0, 60.0), (0.0, 10.0), (12.0, 20.0)], 5.0)
    [(0.0, 20.0), (50.0, 60.0)]
    """
    out: list[tuple[float, float]] = []
    for lo, hi in sorted(regs):
        if out and lo - out[-1][1] < gap:
            out[-1] = (out[-1][0], max(out[-1][1], hi))
        else:
            out.append((lo, hi))
    return out


def _move_into(
    day: Day, plan: NDArray[np.int64], regs: list[tuple[float, float]],
    gap: float, time_limit: float,
) -> NDArray[np.int64] | None:
    """Free the plan in the time regions ``regs`` (start in ``[lo, hi)``),
    re-solve them as one MILP; the better plan or None."""
    inst = day.inst
    tgt = inst.collects.target
    regs = merged_regions(regs, gap)
    s = day.start[plan]
    free = np.zeros(plan.size, dtype=bool)
    for lo, hi in regs:
        free |= (s >= lo) & (s < hi)
    taken = np.zeros(inst.num_targets, dtype=bool)
    taken[tgt[plan[~free]]] = True
    parts = []
    for lo, hi in regs:
        before = np.flatnonzero(s < lo)
        after = np.flatnonzero(s >= hi)
        prev = int(plan[before[-1]]) if before.size else -1
        nxt = int(plan[after[0]]) if after.size else -1
        parts.append(day.candidates(lo, hi, taken, prev, nxt))
    idx = np.unique(np.concatenate(parts))
    warm = plan[free]
    got = day.solve_sub(idx, warm, time_limit)
    if day.w[got].sum() > day.w[warm].sum() + 1e-9:
        cand = np.concatenate([plan[~free], got])
        cand = cand[np.lexsort((cand, day.start[cand]))]
        if is_feasible(Plan(cand), inst):  # the scorer's word
            return cand.astype(np.int64)
    return None
