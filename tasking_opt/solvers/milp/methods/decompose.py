"""Large days: rolling horizon, large-neighbourhood search, global bound.

One MILP over a 5,000-target day (10^5 collects, 3 x 10^6 compact entries)
spends its whole budget in the root LP. Two decompositions keep every
subproblem small, and both keep the plan feasible by construction:

* **rolling horizon** -- walk the day in blocks; in each, solve the
  MILP over the collects that start in ``[T, T + block + overlap)``, image a
  target not yet taken and may follow the last committed collect; commit
  what starts before ``T + block``;
* **LNS** -- repeatedly free the plan inside a time window ``[T0, T1)``,
  keep the rest fixed, and re-solve the window exactly over the collects
  that may follow the last fixed collect before it, may precede the first
  fixed collect after it and image no target taken outside. Windows sweep
  the day with shifting offsets; an improvement is kept.

Rolling blocks use the solver's ``formulation`` option; LNS windows use
``lns_formulation`` (default: the flow model, :data:`LNS_FLOW_SUB_S`).

Because the transition relation is transitive, a chain stays a chain when
a piece between two of its collects is replaced by any chain that fits
between them, so every accepted plan is feasible (and the shared scorer
checks it anyway).

The global bound comes from :mod:`.lagrangian`: multipliers are seeded with
the target-row duals of the block LP relaxations and refined by subgradient
steps, each a longest-path evaluation over the whole day; every evaluation
is a valid upper bound.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ....evaluate import is_feasible
from ....instance import Instance
from ....plan import Plan
from ...base import (
    SolutionStatus,
    SolveParams,
    Termination,
    Timer,
    target_best,
    trivial_bound,
)
from ...base import collect_weights as collect_weight
from ...paths.lagrangian import lagrangian_bound
from ...paths.values import meets
from ..backends.highs import solve_highs
from ..formulations.build import build

__all__ = ["Decomposed", "collect_weight", "solve_decomposed", "target_lns"]

log = logging.getLogger("tasking_opt")

# Subproblems aim at this many collects: big enough to see a few orbits'
# worth of trade-offs, small enough that the strong LP solves in seconds.
SUB_COLLECTS = 4_000
# Shortest block, s: over the poles the engine's 16,868-target day has
# ~1,100 collects a second, so only a block of a few seconds holds
# ~SUB_COLLECTS (with a 60-s floor one held 22,772 collects, 92 M nonzeros:
# 150 s to build at 14 GB, for a 0.5-s solve).
MIN_BLOCK_S = 1.0
# A subproblem with more candidates than this is not built: the warm start
# is kept there (building the clique model alone takes minutes).
MAX_SUB_COLLECTS = 3 * SUB_COLLECTS
# target LNS: windows of a target's best collects tried per target
BEST_WINDOWS = 3
# target LNS, blocked move: planned targets next to the window that may go
# to another pass, and how many of their other windows are freed
MAX_BLOCKERS = 6
BLOCKER_WINDOWS = 2
# LNS windows: at most this many collects, and this many seconds for each
# window's MILP. At the 5,000-target density a window's clique LP is ~30 %
# above its optimum (12 windows of 750 s: 480.1 against 365.4), and HiGHS
# solved 4 of 12 in 40 s: small windows with short limits try many more
# of them (docs/milp.md, (B)).
LNS_COLLECTS = 600
LNS_SUB_S = 2.0
# ... and for windows on the flow model, whose MILPs HiGHS proves in
# ~3-17 s at this size (12 windows of the synthetic day). On the dense
# engine-made days flow windows sweep the day ~4x faster than clique
# ones: 600 s, 5,000 targets 2995.4 against 2990.5, 16,868 targets
# 4624.9 against 4606.0; on the synthetic day (lagrangian-fixing)
# clique windows stay ahead, 3566.2 against 3560.2.
LNS_FLOW_SUB_S = 10.0
# A pass of LNS windows that improves nothing doubles the window and its
# limit, up to this many times the first size.
LNS_GROWTH = 4
# Share of the time limit for the flow LP bound (bound="lp", run last).
F_BOUND = 0.25
# Most the Lagrangian stage (run first) may take; it stops by itself once
# the dual has converged (the synthetic 5,000-target day: 19 s). On the
# engine's 16,868-target day its filled paths are most of the plan, 600 s:
# 4594.5 / 4749.7 (3.27 %) with half the limit, 4571.6 / 4754.5 (3.85 %)
# with a quarter; flow LNS windows on the other half lift the first to
# 4624.9 / 4750.25 (session 12).
F_LAGRANGIAN = 0.5


@dataclass
class Decomposed:
    """Outcome of a decomposition run."""

    plan: Plan
    termination: Termination
    status: SolutionStatus
    bound: float | None
    details: dict[str, Any] = field(default_factory=dict)


class _Day:
    """Shared state: instance, weights, start order, the current plan."""

    def __init__(
        self, instance: Instance, kind: str, params: SolveParams,
        allowed: NDArray[np.bool_] | None = None,
    ):
        self.inst = instance
        # collects subproblems may use (lagrangian-fixing: the survivors)
        self.allowed = allowed
        self.kind = kind
        self.params = params
        self.formulation = params.options.get("formulation", "strong")
        self.w = collect_weight(instance, kind)
        self.wmax = target_best(instance.collects.target, self.w,
                                instance.num_targets)
        self.start = instance.collects.start
        self.order = instance.by_start
        self.s_sorted = self.start[self.order]
        self.subsolves = 0
        self.lp_duals: dict[int, float] = {}

    def candidates(
        self, t0: float, t1: float, taken: NDArray[np.bool_],
        prev: int, nxt: int,
    ) -> NDArray[np.int64]:
        """Sorted collects starting in [t0, t1) that fit between prev/nxt."""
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
        time_limit: float, want_duals: bool = False,
    ) -> NDArray[np.int64]:
        """Best chain over ``idx`` found in ``time_limit`` (global idx)."""
        if idx.size == 0:
            return np.zeros(0, dtype=np.int64)
        if idx.size > MAX_SUB_COLLECTS:
            log.info("subproblem: %d candidates, above %d: warm start kept",
                     idx.size, MAX_SUB_COLLECTS)
            return warm
        b = build(self.inst, self.formulation, self.kind, idx)
        ws = b.warm_start(Plan(warm))
        limit = max(time_limit, 0.5)
        out = solve_highs(
            b.model, time_limit=limit,
            gap=self.params.gap, threads=self.params.threads,
            seed=self.params.seed, warm_start=ws,
            presolve=self.params.options.get("presolve", "auto"),
        )
        self.subsolves += 1
        if out.runtime > limit + 5.0:
            log.info("subproblem: HiGHS ran %.1f s for a %.1f-s limit "
                     "(%d collects, %d nonzeros, %s)", out.runtime, limit,
                     idx.size, out.details.get("nonzeros", -1),
                     out.details.get("highs_status", "?"))
        if out.values is None:
            return warm
        got = b.plan(out.values).collects
        return got if self.w[got].sum() >= self.w[warm].sum() else warm


def _warm_inside(plan: NDArray, idx: NDArray, tgt: NDArray) -> NDArray:
    """Plan collects that are in ``idx``, one per target, in order."""
    keep = plan[np.isin(plan, idx)]
    _, first = np.unique(tgt[keep], return_index=True)
    return keep[np.sort(first)]


def _block_length(day: _Day, block: float,
                  collects: int = SUB_COLLECTS) -> float:
    """``block``, shortened (to no less than 60 s) so that an average
    block holds at most ``collects`` collects."""
    span = float(day.s_sorted[-1] - day.s_sorted[0]) + 1.0
    count = (day.inst.num_collects if day.allowed is None
             else int(day.allowed.sum()))
    density = max(count, 1) / span
    return max(min(block, collects / density), 60.0)


def _local_length(day: _Day, t: float, L: float,
                  collects: int = SUB_COLLECTS) -> float:
    """Block length from ``t``: ``L``, shortened (to no less than
    :data:`MIN_BLOCK_S`) so the block holds at most ``collects``
    collects. On the engine's 16,868-target day the average block of 368 s
    held up to 14,618 candidates over the poles, and each such MILP took
    ~30 s; with a 60-s floor one polar block still held 22,772."""
    lo = int(np.searchsorted(day.s_sorted, t, side="left"))
    k = lo + collects
    if k >= day.s_sorted.shape[0]:
        return L
    return max(min(L, float(day.s_sorted[k]) - t), MIN_BLOCK_S)


def rolling_horizon(
    day: _Day, init: NDArray[np.int64], block: float, overlap: float,
    timer: Timer, budget: float,
) -> NDArray[np.int64]:
    """Plan block by block, committing each block's first part."""
    inst = day.inst
    tgt = inst.collects.target
    taken = np.zeros(inst.num_targets, dtype=bool)
    plan: list[NDArray] = []
    last = -1
    t = float(day.s_sorted[0])
    t_end = float(day.s_sorted[-1])
    L = _block_length(day, block)
    ahead = min(overlap, L)
    stop = timer.elapsed + budget
    while t <= t_end:
        if timer.elapsed >= stop or timer.expired():
            # out of budget: the warm start's remaining chain finishes the
            # day (a sub-chain of a chain is a chain, the relation being
            # transitive), so the plan is whole and feasible
            rest = _rest_of(day, init, last, taken)
            if rest.size:
                plan.append(rest)
            log.info("rolling: budget spent at %.0f s of the day; the "
                     "warm start fills the rest (%d collects)", t, rest.size)
            break
        # dense stretches (polar passes) get shorter blocks: at most
        # SUB_COLLECTS collects per block, like the average block
        Lt = _local_length(day, t, L)
        idx = day.candidates(t, t + Lt + min(ahead, Lt), taken, last, -1)
        warm = _warm_inside(init, idx, tgt)
        blocks_left = max(1.0, (t_end - t) / L)
        share = max((stop - timer.elapsed) / blocks_left, 0.5)
        got = day.solve_sub(idx, warm, share)
        log.info("rolling: block at %.0f s, %d candidates, %d taken",
                 t, idx.size, got.size)
        commit = got[day.start[got] < t + Lt]
        if commit.size:
            plan.append(commit)
            taken[tgt[commit]] = True
            last = int(commit[-1])
        t += Lt
    out = np.concatenate(plan) if plan else np.zeros(0, dtype=np.int64)
    # never worse than the warm start
    return out if day.w[out].sum() >= day.w[init].sum() else init


def _rest_of(
    day: _Day, init: NDArray[np.int64], last: int, taken: NDArray[np.bool_]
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


def lns(
    day: _Day, plan: NDArray[np.int64], block: float, timer: Timer,
    until: float, seed: int, collects: int | None = None,
    sub_time: float | None = None,
) -> tuple[NDArray[np.int64], int]:
    """Re-optimise time windows of ``plan`` until ``until`` (timer s).

    Windows hold at most ``collects`` collects (default
    :data:`LNS_COLLECTS`) and each window's MILP stops after ``sub_time``
    seconds (default :data:`LNS_FLOW_SUB_S` on the flow model, else
    :data:`LNS_SUB_S`). A pass that improves nothing
    doubles both, up to :data:`LNS_GROWTH` times the first size; a pass at
    the largest size that improves nothing ends the search.
    """
    inst = day.inst
    tgt = inst.collects.target
    rng = np.random.default_rng(seed)
    collects = LNS_COLLECTS if collects is None else int(collects)
    if not sub_time:
        sub_time = (LNS_FLOW_SUB_S if day.formulation == "flow"
                    else LNS_SUB_S)
    largest = LNS_GROWTH * collects
    L = _block_length(day, block, collects)
    t_lo, t_hi = float(day.s_sorted[0]), float(day.s_sorted[-1]) + 1.0
    passes = 0
    while timer.elapsed < until:
        improved = False
        off = rng.uniform(0, L) if passes else 0.0
        t0 = t_lo - off
        while t0 < t_hi and timer.elapsed < until:
            t1 = t0 + _local_length(day, t0, L, collects)
            s = day.start[plan]
            inside = (s >= t0) & (s < t1)
            before = np.flatnonzero(s < t0)
            after = np.flatnonzero(s >= t1)
            prev = int(plan[before[-1]]) if before.size else -1
            nxt = int(plan[after[0]]) if after.size else -1
            taken = np.zeros(inst.num_targets, dtype=bool)
            taken[tgt[plan[~inside]]] = True
            idx = day.candidates(t0, t1, taken, prev, nxt)
            warm = plan[inside]
            left = until - timer.elapsed
            got = day.solve_sub(idx, warm, min(left, sub_time))
            if day.w[got].sum() > day.w[warm].sum() + 1e-9:
                plan = np.concatenate(
                    [plan[before], got, plan[after]]
                ).astype(np.int64)
                improved = True
            t0 = t1
        passes += 1
        log.info("lns: pass %d done at %.0f s, value %.3f", passes,
                 timer.elapsed, float(day.w[plan].sum()))
        if not improved and passes > 1:
            if collects >= largest:
                break
            # a local optimum for windows of this size: larger windows
            # (and limits) can still move targets between them
            collects, sub_time = 2 * collects, 2.0 * sub_time
            block *= 2.0
            L = _block_length(day, block, collects)
            log.info("lns: windows of %d collects, %.1f s", collects,
                     sub_time)
    return plan, passes


def target_lns(
    day: _Day, plan: NDArray[np.int64], timer: Timer, until: float,
    sizes: tuple[int, ...] = (600, 1500, 3000, 6000),
    sub_time: float = 5.0, focus: NDArray[np.bool_] | None = None,
    chain: bool = True, stop_at: float = math.inf,
) -> tuple[NDArray[np.int64], int]:
    """Passes of :func:`target_lns_pass` with growing regions.

    Measured on the engine-made 600-target day (1000 m): LNS left three
    targets below their best (533.4 of 534); regions of 600 collects moved
    one, 1,500 the rest -- 534.0, the trivial bound, so proven optimal.
    Stops once no ``focus`` target is below its best, or the plan's weight
    reaches ``stop_at`` (a known bound).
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


def _reached(day: _Day, plan: NDArray[np.int64], stop_at: float) -> bool:
    """The plan's weight is within the value tolerance of ``stop_at``."""
    return meets(day.w[plan].sum(), stop_at)


def _short_targets(
    day: _Day, plan: NDArray[np.int64], focus: NDArray[np.bool_] | None,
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


def target_lns_pass(
    day: _Day, plan: NDArray[np.int64], timer: Timer, until: float,
    region_collects: int = 600, sub_time: float = 5.0,
    focus: NDArray[np.bool_] | None = None, chain: bool = True,
    stop_at: float = math.inf,
) -> tuple[NDArray[np.int64], int]:
    """Move targets imaged below their best weight to a better pass, and
    put targets left out of the plan into it.

    Time-window LNS cannot move a target from one pass to another hours
    later: the target is taken outside the window. Here each neighbourhood
    of a planned target is *two* regions, around the target's planned
    collect and around its better collects; both are freed together and
    re-solved as one MILP (the candidates of each region fit between that
    region's fixed neighbours, so splicing keeps the plan feasible by
    transitivity). Regions closer than twice the slew horizon are merged
    into one. A target left out gets one region, around its better
    collects.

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
        windows of the targets planned next to it freed too
        (:func:`_blockers_elsewhere`): room made by moving a neighbour to
        another pass.
    stop_at
        Stop once the plan's weight reaches it (a known bound).

    Returns
    -------
    plan, improved
        The best plan and how many neighbourhoods improved it.
    """
    inst = day.inst
    c = inst.collects
    tgt = c.target
    w = day.w
    span = float(day.s_sorted[-1] - day.s_sorted[0]) + 1.0
    r = 0.5 * region_collects * span / max(inst.num_collects, 1)
    gap = 2.0 * inst.slew.horizon
    wmax = day.wmax
    improved = 0
    fails = 0
    for t in _short_targets(day, plan, focus):
        # dense days (engine-made 1200 targets) give no move at all: stop
        # a pass after 20 fruitless neighbourhoods in a row
        # and no neighbourhood that cannot finish: HiGHS's presolve of a
        # big pairwise model does not stop at its time limit
        if until - timer.elapsed < 0.5 * sub_time or fails >= 20:
            break
        mine = plan[tgt[plan] == t]
        if mine.size and w[mine[0]] >= wmax[t] - 1e-9:
            continue  # brought to its best by an earlier neighbourhood
        a = int(mine[0]) if mine.size else -1
        have = w[a] if a >= 0 else 0.0
        better = np.flatnonzero((tgt == t) & (w > have + 1e-9))
        if day.allowed is not None:
            better = better[day.allowed[better]]
        if better.size == 0:
            continue
        # one neighbourhood per window of better collects, the window with
        # the best collect first (then the earliest): a target with best
        # collects on several passes, hours apart, made one region spanning
        # them all (up to 89,000 candidates on the synthetic 5,000-target
        # day); a target left out of the plan may also go in below its
        # best (the engine-made 1200-target day's optimum takes one such)
        moved = False
        for b in _by_window_best_first(day, better)[:BEST_WINDOWS]:
            if until - timer.elapsed < 0.5 * sub_time:
                break
            regs = [(float(day.start[b].min()) - r,
                     float(day.start[b].max()) + r)]
            if a >= 0:
                regs.append((float(day.start[a]) - r,
                             float(day.start[a]) + r))
            new = _move_into(day, plan, regs, gap,
                             min(until - timer.elapsed, sub_time))
            if new is None and chain:
                regs += _blockers_elsewhere(day, plan, b, r)
                new = _move_into(day, plan, regs, gap,
                                 min(until - timer.elapsed, sub_time))
            if new is not None:
                plan, moved = new, True
                break
        if moved:
            improved += 1
            fails = 0
            if _reached(day, plan, stop_at):
                break
        else:
            fails += 1
    return plan, improved


def _by_window_best_first(
    day: _Day, idx: NDArray[np.int64],
) -> list[NDArray[np.int64]]:
    """Collects ``idx`` grouped by window, the window holding the highest
    weight first (ties: lower window id)."""
    uw, inv = np.unique(day.inst.collects.window[idx], return_inverse=True)
    top = np.full(uw.size, -np.inf)
    np.maximum.at(top, inv, day.w[idx])
    return [idx[inv == j] for j in np.lexsort((uw, -top))]


def _blockers_elsewhere(
    day: _Day, plan: NDArray[np.int64], b: NDArray[np.int64], r: float,
) -> list[tuple[float, float]]:
    """Regions around the other windows of the targets planned next to
    collects ``b`` (within a slew horizon), so that one MILP can move such
    a target to another pass and make room at ``b``.

    Each such target gets its ``BLOCKER_WINDOWS`` windows of highest weight
    besides the planned one, each a region of half the radius ``r``.
    """
    inst = day.inst
    c = inst.collects
    h = inst.slew.horizon
    s = day.start[plan]
    near = plan[(s >= float(day.start[b].min()) - h)
                & (s <= float(c.end[b].max()) + h)]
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


def _merged(regs: list[tuple[float, float]],
            gap: float) -> list[tuple[float, float]]:
    """Sorted regions, those closer than ``gap`` merged into one: the
    candidates of each region fit between that region's fixed neighbours,
    and regions ``gap`` apart cannot conflict with each other."""
    out: list[tuple[float, float]] = []
    for lo, hi in sorted(regs):
        if out and lo - out[-1][1] < gap:
            out[-1] = (out[-1][0], max(out[-1][1], hi))
        else:
            out.append((lo, hi))
    return out


def _move_into(
    day: _Day, plan: NDArray[np.int64], regs: list[tuple[float, float]],
    gap: float, time_limit: float,
) -> NDArray[np.int64] | None:
    """Free the plan in the time regions ``regs`` (start in ``[lo, hi)``),
    re-solve them as one MILP; the better plan or None."""
    inst = day.inst
    tgt = inst.collects.target
    regs = _merged(regs, gap)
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


def solve_decomposed(
    instance: Instance,
    params: SolveParams,
    method: str,
    init: Plan | None,
    timer: Timer,
) -> Decomposed:
    """Rolling horizon (``method="rolling"``) or LNS (``"lns"``; after a
    rolling horizon when there is no warm start).

    Parameters
    ----------
    instance
        The instance.
    params
        Common options and the ``milp`` options (``objective``, ``block``,
        ``overlap``, ``bound``).
    method
        ``"rolling"`` or ``"lns"``.
    init
        Warm-start plan (or None: start empty).
    timer
        The solve's clock (its limit is the whole budget).

    Returns
    -------
    Decomposed
        A feasible plan, and an upper bound when ``bound != "none"``.
    """
    o = params.options
    kind = o["objective"]
    day = _Day(instance, kind, params)
    base = (
        init.collects if init is not None else np.zeros(0, dtype=np.int64)
    )
    limit = params.time_limit if math.isfinite(params.time_limit) else 600.0
    details: dict[str, Any] = {}
    bound = None
    if o["bound"] == "lagrangian":
        # first, so that its best repaired path can seed the plan: on the
        # engine's 16,868-target day those beat every heuristic (4412.7
        # against 3768.5 from the rolling horizon over the warm start)
        # (not the ng relaxation after it: on the engine-made 5,000-target
        # day its 10-s passes gave 3228.1 after 24 steps from the
        # converged no-return multipliers, whose bound is 3218.8)
        lag = lagrangian_bound(
            instance, day.w, lower=float(day.w[base].sum()),
            iterations=10_000, time_limit=F_LAGRANGIAN * limit,
        )
        bound = lag.bound
        details.update(bound_iterations=lag.iterations,
                       bound_source="lagrangian",
                       lagrangian_plan=round(lag.plan_value, 6))
        if (lag.plan_value > float(day.w[base].sum())
                and is_feasible(Plan(lag.plan), instance)):
            base = lag.plan
    # budget: the rolling horizon gets 40 % of the limit before the LNS
    # (without a warm start), or (rolling alone) all that the bound
    # leaves; the flow LP runs last on the last 25 %
    if method == "lns":
        # from a warm start, LNS only: on the engine-made 5,000-target day
        # the rolling horizon's 300 s left the polished start (2984.2) as
        # it was, while LNS windows from it reached 2989.3 in the same time
        roll = 0.4 * limit if init is None else 0.0
    elif o["bound"] == "lp":
        roll = (1.0 - F_BOUND) * limit
    else:
        roll = max(limit - timer.elapsed, 0.0)
    plan = (rolling_horizon(day, base, o["block"], o["overlap"], timer,
                            roll) if roll > 0 else base)
    details.update(rolling_value=float(day.w[plan].sum()),
                   block_s=round(_block_length(day, o["block"]), 1))
    if method == "lns":
        until = limit * (1.0 - F_BOUND) if o["bound"] == "lp" else limit
        # flow windows by default (LNS_FLOW_SUB_S)
        day.formulation = o.get("lns_formulation") or "flow"
        plan, passes = lns(
            day, plan, o["block"] * 0.5, timer, until, params.seed,
            collects=o.get("lns_collects"), sub_time=o.get("lns_time"),
        )
        details["lns_passes"] = passes
    details["subproblems"] = day.subsolves
    value = float(day.w[plan].sum())
    if o["bound"] == "lp":
        left = max(limit - timer.elapsed, 1.0)
        b = build(instance, "flow", kind)
        out = solve_highs(b.model, relax=True, lp_solver="ipm",
                          time_limit=left, threads=params.threads)
        if out.bound is not None:
            # IPM stops at a relative duality gap of ~1e-8: pad by that
            bound = out.bound * (1 + 1e-7) + 1e-7
            details["bound_source"] = "flow LP (IPM)"
        else:
            bound = trivial_bound(instance, kind)
            details["bound_source"] = "targets (LP unfinished)"
    term = Termination.TIME_LIMIT
    status = SolutionStatus.FEASIBLE
    if bound is not None and bound - value <= params.gap * max(bound, 1e-9):
        term = Termination.GAP
    return Decomposed(
        Plan(np.asarray(plan, dtype=np.int64)), term, status, bound, details
    )
