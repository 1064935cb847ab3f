"""The graph solver on a day with onboard storage: a Lagrangian over the
storage rows beside the target rows, one longest path per satellite over
its collects *and* downlink slots.

The problem (docs/resources.md, rules 2 and 3): choose, per satellite, a
sequence of collects and downlinks in which each activity may follow the
one before (collect pairs by the instance's transitions, pairs with a
downlink by the slew time between their lines of sight), each target at
most once, and the planned storage never above the capacity. A collect
adds its data ``a_c`` at its start; a downlink moves ``m_d = min(stored,
r_d)`` at its end, ``r_d = downlink_rate x slot length``.

Every feasible plan, with ``m_d`` the volume its downlinks move, meets

* a **storage row** ``R_c`` at the start of every collect ``c`` of the
  satellite (taken or not): ``init + sum_{c' starts <= c} a x - sum_{d
  ends <= start_c} m <= cap`` (the level there is the level after the last
  event, which never exceeds the capacity);
* a **level row** ``N_d`` at the end of every downlink: ``m_d <= init +
  sum_{c starts < end_d} a x - sum_{d' before d} m``
  (a downlink moves no more than is aboard);
* ``0 <= m_d <= r_d y_d``.

Dualising the target rows (``lambda``) and both row sets (``mu``, ``nu``
>= 0) leaves, per satellite, a longest path over the merged activities
with weights

    collect c:   w_c - lambda_t(c) - a_c (M_c - N_c)
    downlink d:  r_d max(0, pi_d),  pi_d = M(after d) - nu(from d on)

(``M_c``: the ``mu`` of the rows at or after ``c``'s start; ``N_c``: the
``nu`` of the downlinks ending after it), plus the constant ``sum lambda
+ sum mu (cap - init) + sum nu init``. Every feasible plan scores at most
this for any multipliers >= 0, so ``L`` is an upper bound; the rows are
scaled by the satellite's largest collect volume so that one subgradient
step moves all multipliers alike. The battery (rule 5) is left out of the
relaxation: dropping a constraint keeps it a bound. The collect-to-collect
part of each path is the plain chain (targets may repeat), so the bound
reported is the smaller of ``L`` and the no-resource bound of the
target-aware chains (also valid: the resources only remove plans).

Each step's path gives plans: its collects with each target's best kept,
flown with the path's own downlinks (collects that would overfill the
storage dropped) and, separately, handed to
:func:`~tasking_opt.solvers.downlinks.schedule_downlinks` (which also
keeps the battery above its minimum); every candidate is checked by the
scorer's :func:`~tasking_opt.evaluate.is_feasible`, and the best is kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np
from numpy.typing import NDArray

from ...evaluate import is_feasible
from ...instance import Instance
from ...plan import Plan
from ...transitions import ranges
from ..base import Timer
from ..downlinks import schedule_downlinks
from ..heuristics.local_search import fill_gaps
from ..paths.chains import repair

__all__ = ["ResourcePaths", "ResourceRun", "fill_and_fly", "plans_storage",
           "resource_lagrangian"]

#: a pair with a downlink is kept in the relaxation when it is late by at
#: most this (s): a wider path set keeps the bound, and the plans are
#: checked by the scorer anyway
PAIR_TOL = 1e-9


def plans_storage(instance: Instance) -> bool:
    """Whether some satellite models data with a storage capacity (the
    storage rows exist).

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> plans_storage(chain_instance(3))
    False
    """
    ob = instance.onboard
    return ob is not None and any(
        r.models_data and r.storage_capacity is not None
        for r in ob.resources)


def _pairs(t_end: NDArray, los_end: NDArray, start: NDArray,
           los_start: NDArray, slew, reach: float
           ) -> tuple[NDArray, NDArray, NDArray]:
    """Which of the activities ``start`` (sorted) may follow each of the
    ends ``t_end``: CSR ``(ptr, idx)`` of the explicit ones (starting
    within ``reach`` s of the end) and, per end, the first index from which
    every activity may follow."""
    lo = np.searchsorted(start, t_end - PAIR_TOL, side="left")
    hi = np.searchsorted(start, t_end + reach, side="left")
    cnt = hi - lo
    src = np.repeat(np.arange(t_end.size), cnt)
    dst = ranges(lo, cnt)
    if src.size:
        need = slew.slew_time(los_end[src], los_start[dst])
        ok = t_end[src] + need <= start[dst] + PAIR_TOL
        src, dst = src[ok], dst[ok]
    ptr = np.zeros(t_end.size + 1, dtype=np.int64)
    ptr[1:] = np.cumsum(np.bincount(src, minlength=t_end.size))
    return ptr, dst.astype(np.int64), hi.astype(np.int64)


@dataclass
class _Satellite:
    """One satellite's merged activities and storage rows (local indices:
    collects ``lo + i``, downlinks ``dl[j]``, sorted by start)."""

    s: int
    lo: int
    m: int
    order: NDArray[np.int64]        # local collects by start
    far: NDArray[np.int64]
    ptr: NDArray[np.int64]
    first: NDArray[np.int64]
    same_next: NDArray[np.bool_]
    cstart: NDArray[np.float64]
    dl: NDArray[np.int64]
    dstart: NDArray[np.float64]
    c2d: tuple[NDArray, NDArray, NDArray]
    d2d: tuple[NDArray, NDArray, NDArray]
    d2c: tuple[NDArray, NDArray, NDArray]  # positions in start order
    rows: bool = False
    a: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    r: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    cap: float = 0.0
    init: float = 0.0
    cs: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    dend: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    end_rank: NDArray[np.int64] = field(
        default_factory=lambda: np.zeros(0, np.int64))
    de: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))


class ResourcePaths:
    """The merged longest paths of every satellite, for any multipliers.

    Parameters
    ----------
    instance
        An instance with onboard resources.
    """

    def __init__(self, instance: Instance) -> None:
        ob = instance.onboard
        if ob is None:
            raise ValueError("ResourcePaths needs instance.onboard")
        self.instance = instance
        t, c, d = instance.transitions, instance.collects, ob.downlinks
        cptr = instance.satellite_collect_ptr
        self.sats: list[_Satellite] = []
        for s in range(instance.num_satellites):
            lo, hi = int(cptr[s]), int(cptr[s + 1])
            m = hi - lo
            slew = instance.satellites.slew(s)  # type: ignore[union-attr]
            reach = slew.horizon + 1.0
            cstart = np.asarray(c.start[lo:hi], dtype=np.float64)
            cend = np.asarray(c.end[lo:hi], dtype=np.float64)
            order = np.argsort(cstart, kind="stable").astype(np.int64)
            cs = cstart[order]
            dl = np.flatnonzero(d.satellite == s).astype(np.int64)
            ds, de = d.start[dl], d.end[dl]
            rp0, rp1 = int(t.ptr[lo]), int(t.ptr[hi])
            far = np.minimum(np.asarray(t.far[lo:hi], np.int64) - lo, m)
            ptr = np.asarray(t.ptr[lo:hi + 1], np.int64) - rp0
            first = np.asarray(t.first[rp0:rp1], np.int64) - lo
            win = np.asarray(t.window_of[lo:hi])
            same = np.zeros(m, dtype=bool)
            if m > 1:
                same[:-1] = win[1:] == win[:-1]
            c2d = _pairs(cend, c.los_end[lo:hi], ds, d.los_start[dl], slew,
                         reach)
            d2d = _pairs(de, d.los_end[dl], ds, d.los_start[dl], slew, reach)
            d2c = _pairs(de, d.los_end[dl], cs,
                         c.los_start[lo:hi][order], slew, reach)
            sat = _Satellite(s, lo, m, order, far, ptr, first, same, cstart,
                             dl, ds, c2d, d2d, d2c)
            res = ob.resources[s]
            if res.models_data and res.storage_capacity is not None:
                dur = cend - cstart
                a = (np.full(m, float(res.collect_data))
                     if res.collect_data is not None
                     else float(res.payload_rate) * dur)  # type: ignore[arg-type]
                unit = float(a.max()) if m and a.max() > 0 else \
                    float(res.storage_capacity)
                rate = res.downlink_rate or 0.0
                sat.rows = True
                sat.a = a / unit
                sat.r = rate * (de - ds) / unit
                sat.cap = float(res.storage_capacity) / unit
                sat.init = float(res.initial_storage) / unit
                sat.cs = cs
                sat.dend = de
                rank_order = np.argsort(de, kind="stable")
                sat.end_rank = np.empty(dl.size, np.int64)
                sat.end_rank[rank_order] = np.arange(dl.size)
                sat.de = de[rank_order]
            self.sats.append(sat)

    @property
    def row_sizes(self) -> list[tuple[int, int]]:
        """Per satellite, the number of storage rows and level rows."""
        return [(sat.m, sat.dl.size) if sat.rows else (0, 0)
                for sat in self.sats]

    def weights(self, sat: _Satellite, wc: NDArray, mu: NDArray,
                nu: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        """Modified collect and downlink weights of one satellite, and
        the downlinks' price ``pi`` (see the module notes)."""
        if not sat.rows:
            return wc, np.zeros(sat.dl.size), np.zeros(sat.dl.size)
        # suffix sums: mu over start-order positions, nu over end ranks
        smu = np.concatenate([np.cumsum(mu[::-1])[::-1], [0.0]])
        snu = np.concatenate([np.cumsum(nu[::-1])[::-1], [0.0]])
        mc = smu[np.searchsorted(sat.cs, sat.cstart, side="left")]
        nc = snu[np.searchsorted(sat.de, sat.cstart, side="right")]
        pi = smu[np.searchsorted(sat.cs, sat.dend, side="left")] \
            - snu[sat.end_rank]
        return wc - sat.a * (mc - nc), sat.r * np.maximum(pi, 0.0), pi

    def relaxed(self, w: NDArray, lam: NDArray, mus: list[NDArray],
                nus: list[NDArray]
                ) -> tuple[float, NDArray[np.int64], NDArray[np.int64],
                           list[tuple[NDArray, NDArray]]]:
        """The relaxed problem at the multipliers: ``L``, the paths'
        collects and downlinks (global), and per satellite the slacks of
        its storage and level rows (the subgradient in ``mu``, ``nu``).

        Parameters
        ----------
        w
            ``(n,)`` collect weights.
        lam
            ``(num_targets,)`` target multipliers >= 0.
        mus, nus
            Per satellite, ``(rows,)`` multipliers >= 0 of its storage
            rows (collects by start) and level rows (downlinks by end), of
            the sizes :attr:`row_sizes` gives.

        Returns
        -------
        value, collects, downlinks, slacks
            ``L``, at least every feasible plan's weight.
        """
        base = w - lam[self.instance.collects.target]
        value = float(lam.sum())
        path_c: list[NDArray] = []
        path_d: list[NDArray] = []
        g_rows: list[tuple[NDArray, NDArray]] = []
        for sat, mu, nu in zip(self.sats, mus, nus, strict=True):
            wc, wd, pi = self.weights(sat, base[sat.lo:sat.lo + sat.m],
                                      mu, nu)
            v, pc, pd = self.path(sat, wc, wd)
            value += v
            path_c.append(pc)
            path_d.append(pd)
            if sat.rows:
                value += float(mu.sum()) * (sat.cap - sat.init) \
                    + float(nu.sum()) * sat.init
                g_rows.append(_row_slacks(sat, pc - sat.lo, pd, pi))
            else:
                g_rows.append((np.zeros(0), np.zeros(0)))
        collects = np.concatenate([np.zeros(0, np.int64), *path_c])
        downlinks = np.concatenate([np.zeros(0, np.int64), *path_d])
        return value, collects, downlinks, g_rows

    def path(self, sat: _Satellite, wc: NDArray, wd: NDArray
             ) -> tuple[float, NDArray[np.int64], NDArray[np.int64]]:
        """Longest merged path of one satellite: value, its collects
        (global, by start) and its downlinks (global, by start)."""
        val, cs, ds = _merged_path(
            np.ascontiguousarray(wc, dtype=np.float64),
            np.ascontiguousarray(wd, dtype=np.float64), sat.order, sat.far,
            sat.ptr, sat.first, sat.same_next, sat.cstart, sat.dstart,
            *sat.c2d, *sat.d2d, *sat.d2c)
        return val, cs + sat.lo, sat.dl[ds]


@numba.njit(cache=True, nogil=True)
def _merged_path(wc, wd, order, far, ptr, first, same_next, cstart, dstart,
                 c2d_ptr, c2d_idx, c_dfar, d2d_ptr, d2d_idx, d_dfar,
                 d2c_ptr, d2c_pos, d_cfar):  # pragma: no cover - compiled
    """Backward DP over collects and downlinks in decreasing start.

    A collect's successors: the chain DP's (``far`` suffix and window
    tails, :mod:`tasking_opt.solvers.paths.chains`), the downlinks of its
    explicit list and every downlink from ``c_dfar`` on; a downlink's: the
    downlinks of its list and from ``d_dfar`` on, the collects of its list
    and every collect from start-order position ``d_cfar`` on. ``nxt``
    codes: ``>= 0`` a collect, ``<= -2`` downlink ``-(code + 2)``."""
    m = wc.shape[0]
    nd = wd.shape[0]
    valc = np.zeros(m)
    nxtc = np.full(m, -1, dtype=np.int64)
    vald = np.zeros(nd)
    nxtd = np.full(nd, -1, dtype=np.int64)
    sw = np.zeros(m)
    swi = np.full(m, -1, dtype=np.int64)
    sg = np.full(m + 1, -np.inf)
    sgi = np.full(m + 1, -1, dtype=np.int64)
    g = m
    sp = np.full(m + 1, -np.inf)
    spi = np.full(m + 1, -1, dtype=np.int64)
    sd = np.full(nd + 1, -np.inf)
    sdi = np.full(nd + 1, -1, dtype=np.int64)
    k = m - 1
    j = nd - 1
    while k >= 0 or j >= 0:
        if j < 0 or (k >= 0 and cstart[order[k]] >= dstart[j]):
            c = order[k]
            best = 0.0
            arg = -1
            f = far[c]
            if f < m:
                while g > f:
                    g -= 1
                    if valc[g] >= sg[g + 1]:
                        sg[g] = valc[g]
                        sgi[g] = g
                    else:
                        sg[g] = sg[g + 1]
                        sgi[g] = sgi[g + 1]
                if sg[f] > best:
                    best = sg[f]
                    arg = sgi[f]
            for e in range(ptr[c], ptr[c + 1]):
                i = first[e]
                if i < m and sw[i] > best:
                    best = sw[i]
                    arg = swi[i]
            q = c_dfar[c]
            if q < nd and sd[q] > best:
                best = sd[q]
                arg = -(sdi[q] + 2)
            for e in range(c2d_ptr[c], c2d_ptr[c + 1]):
                jj = c2d_idx[e]
                if vald[jj] > best:
                    best = vald[jj]
                    arg = -(jj + 2)
            v = wc[c] + best
            valc[c] = v
            nxtc[c] = arg
            if same_next[c] and sw[c + 1] > v:
                sw[c] = sw[c + 1]
                swi[c] = swi[c + 1]
            else:
                sw[c] = v
                swi[c] = c
            if v >= sp[k + 1]:
                sp[k] = v
                spi[k] = c
            else:
                sp[k] = sp[k + 1]
                spi[k] = spi[k + 1]
            k -= 1
        else:
            best = 0.0
            arg = -1
            q = d_dfar[j]
            if q < nd and sd[q] > best:
                best = sd[q]
                arg = -(sdi[q] + 2)
            for e in range(d2d_ptr[j], d2d_ptr[j + 1]):
                jj = d2d_idx[e]
                if vald[jj] > best:
                    best = vald[jj]
                    arg = -(jj + 2)
            p = d_cfar[j]
            if p < m and sp[p] > best:
                best = sp[p]
                arg = spi[p]
            for e in range(d2c_ptr[j], d2c_ptr[j + 1]):
                c = order[d2c_pos[e]]
                if valc[c] > best:
                    best = valc[c]
                    arg = c
            v = wd[j] + best
            vald[j] = v
            nxtd[j] = arg
            if v >= sd[j + 1]:
                sd[j] = v
                sdi[j] = j
            else:
                sd[j] = sd[j + 1]
                sdi[j] = sdi[j + 1]
            j -= 1
    # the best first activity (the empty path is worth 0)
    best = 0.0
    node = -1
    for c in range(m):
        if valc[c] > best:
            best = valc[c]
            node = c
    for jj in range(nd):
        if vald[jj] > best:
            best = vald[jj]
            node = -(jj + 2)
    cs = np.zeros(m, dtype=np.int64)
    ds = np.zeros(nd, dtype=np.int64)
    nc = 0
    ndl = 0
    while node != -1:
        if node >= 0:
            cs[nc] = node
            nc += 1
            node = nxtc[node]
        else:
            jj = -(node + 2)
            ds[ndl] = jj
            ndl += 1
            node = nxtd[jj]
    return best, cs[:nc], ds[:ndl]


@dataclass
class ResourceRun:
    """What :func:`resource_lagrangian` found.

    Attributes
    ----------
    plan
        The best feasible plan (collects and downlinks).
    plan_value
        Its weight (sum of the collect weights).
    bound
        The smallest ``L`` seen (``inf`` if no step ran).
    iterations
        Longest-path steps.
    stopped
        ``"iterations"``, ``"gap"``, ``"time_limit"``, ``"converged"``
        or ``"stationary"``.
    source
        Where the best plan came from: ``"initial"``, ``"path"`` (the
        path's downlinks), ``"schedule"`` (the path's collects through
        :func:`~tasking_opt.solvers.downlinks.schedule_downlinks`) or
        ``"filled"``.
    lower, upper
        Per step, the best plan value and bound so far.
    multipliers
        ``(lam, mus, nus)`` of the best bound (None before any step).
    """

    plan: Plan
    plan_value: float
    bound: float = math.inf
    iterations: int = 0
    stopped: str = "iterations"
    source: str = "initial"
    lower: list[float] = field(default_factory=list)
    upper: list[float] = field(default_factory=list)
    multipliers: tuple[NDArray, list[NDArray], list[NDArray]] | None = None


def _trim_storage(instance: Instance, collects: NDArray[np.int64],
                  downlinks: NDArray[np.int64]) -> NDArray[np.int64]:
    """``collects`` without those that would overfill the storage beside
    ``downlinks`` (walked in the scorer's event order)."""
    ob = instance.onboard
    assert ob is not None
    c, d = instance.collects, ob.downlinks
    keep = np.ones(collects.size, dtype=bool)
    sat_of = instance.collect_satellite[collects]
    for s, res in enumerate(ob.resources):
        cap = res.storage_capacity
        if not res.models_data or cap is None:
            continue
        mine = np.flatnonzero(sat_of == s)
        dl = downlinks[d.satellite[downlinks] == s]
        rate = res.downlink_rate or 0.0
        # (time, 0 = downlink end first on a tie, position or -1 - index)
        events = [(float(c.start[collects[i]]), 1, int(i)) for i in mine]
        events += [(float(d.end[j]), 0, -1 - int(j)) for j in dl]
        stored = float(res.initial_storage)
        margin = 1e-9 * cap
        for _, _, i in sorted(events):
            if i >= 0:
                a = collects[i]
                data = res.data_per_collect(float(c.end[a] - c.start[a]))
                if stored + data > cap + margin:
                    keep[i] = False
                else:
                    stored += data
            else:
                j = -1 - i
                stored = max(0.0, stored - rate * float(d.end[j]
                                                        - d.start[j]))
    return collects[keep]


def _candidates(instance: Instance, w: NDArray, collects: NDArray[np.int64],
                downlinks: NDArray[np.int64]) -> list[tuple[str, Plan]]:
    """Feasible plans from one path's repaired collects and downlinks."""
    out = []
    kept = _trim_storage(instance, collects, downlinks)
    own = Plan(kept, downlinks=np.sort(downlinks))
    if is_feasible(own, instance):
        out.append(("path", own))
    flown = schedule_downlinks(instance, Plan(collects))
    if is_feasible(flown, instance):
        out.append(("schedule", flown))
    return out


def resource_lagrangian(
    instance: Instance,
    weights: NDArray[np.float64],
    *,
    initial: Plan | None = None,
    multipliers: NDArray[np.float64] | None = None,
    iterations: int = 200,
    step: float = 1.0,
    patience: int = 3,
    gap: float = 1e-4,
    timer: Timer | None = None,
    paths: ResourcePaths | None = None,
) -> ResourceRun:
    """Subgradient on the target, storage and level multipliers together.

    Parameters
    ----------
    instance
        An instance with onboard resources.
    weights
        ``(n,)`` collect weights (>= 0).
    initial
        A feasible plan (collects and downlinks) to start from.
    multipliers
        ``(num_targets,)`` starting target multipliers (default 0); the
        storage and level multipliers start at 0.
    iterations, step, patience, gap, timer
        As in :func:`~.lagrangian.lagrangian`: at most ``iterations``
        paths; Polyak factor ``step``, halved after ``patience`` steps
        without a better bound; stop once ``(UB - LB) / UB <= gap``, after
        5 x ``patience`` steps without one, or when ``timer`` expires.
    paths
        A prebuilt :class:`ResourcePaths` (built here if None).

    Returns
    -------
    ResourceRun
        The best feasible plan and the smallest bound ``L`` (an upper
        bound on every feasible plan's weight).
    """
    timer = timer or Timer()
    paths = paths or ResourcePaths(instance)
    w = np.asarray(weights, dtype=np.float64)
    tgt = instance.collects.target.astype(np.int64)
    nt = instance.num_targets
    lam = np.zeros(nt) if multipliers is None else \
        np.array(multipliers, dtype=np.float64)
    mus = [np.zeros(r) for r, _ in paths.row_sizes]
    nus = [np.zeros(q) for _, q in paths.row_sizes]
    plan0 = initial if initial is not None else Plan([])
    run = ResourceRun(plan0, float(w[plan0.collects].sum()))
    theta, stall, since_gain, step_s = step, 0, 0, 0.0
    while run.iterations < iterations:
        if timer.expired() or timer.remaining < step_s:
            run.stopped = "time_limit"
            return run
        t_step = timer.elapsed
        run.iterations += 1
        value, collects, downlinks, g_rows = paths.relaxed(w, lam, mus, nus)
        if value < run.bound - 1e-12 * max(1.0, abs(value)):
            run.bound = value
            run.multipliers = (lam.copy(), [x.copy() for x in mus],
                               [x.copy() for x in nus])
            stall = since_gain = 0
        else:
            stall += 1
            since_gain += 1
            if stall >= patience:
                theta, stall = theta * 0.5, 0
        rep = repair(collects, tgt, w)
        for source, plan in _candidates(instance, w, rep, downlinks):
            pv = float(w[plan.collects].sum())
            if pv > run.plan_value + 1e-12:
                run.plan, run.plan_value, run.source = plan, pv, source
        run.lower.append(run.plan_value)
        run.upper.append(run.bound)
        step_s = max(step_s, timer.elapsed - t_step)
        if run.bound - run.plan_value <= gap * max(1.0, run.bound):
            run.stopped = "gap"
            return run
        if since_gain >= 5 * patience:
            run.stopped = "converged"
            return run
        g_lam = 1.0 - np.bincount(tgt[collects], minlength=nt)
        if not _polyak_step(lam, mus, nus, g_lam, g_rows,
                            theta * (value - run.plan_value)):
            run.stopped = "stationary"
            return run
    run.stopped = "iterations"
    return run


def _polyak_step(lam: NDArray[np.float64], mus: list[NDArray[np.float64]],
                 nus: list[NDArray[np.float64]], g_lam: NDArray[np.float64],
                 g_rows: list[tuple[NDArray, NDArray]], scale: float) -> bool:
    """One projected Polyak step on all multipliers at once, in place:
    each moves by ``scale / |g|^2`` times its subgradient, kept ``>= 0``
    (components at 0 that would go below it do not count in ``|g|``).
    False where the projected subgradient is 0 (no step: stationary)."""
    g_lam[(lam <= 0) & (g_lam > 0)] = 0.0
    norm = float(g_lam @ g_lam)
    for (gm, gn), mu, nu in zip(g_rows, mus, nus, strict=True):
        gm[(mu <= 0) & (gm > 0)] = 0.0
        gn[(nu <= 0) & (gn > 0)] = 0.0
        norm += float(gm @ gm) + float(gn @ gn)
    if norm == 0.0:
        return False
    t = scale / norm
    np.maximum(0.0, lam - t * g_lam, out=lam)
    for (gm, gn), mu, nu in zip(g_rows, mus, nus, strict=True):
        np.maximum(0.0, mu - t * gm, out=mu)
        np.maximum(0.0, nu - t * gn, out=nu)
    return True


def _row_slacks(sat: _Satellite, pc: NDArray[np.int64], pd: NDArray[np.int64],
                pi: NDArray) -> tuple[NDArray, NDArray]:
    """Slack of every storage row and level row on one path (the
    subgradient of ``L`` in ``mu`` and ``nu``); ``pc`` local collects,
    ``pd`` global downlinks."""
    j = np.searchsorted(sat.dl, pd)          # local downlink positions
    moved = np.where(pi[j] > 0, sat.r[j], 0.0)
    # data added by the path's collects, by start
    st = np.sort(sat.cstart[pc])
    a_cum = np.concatenate([[0.0], np.cumsum(sat.a[pc][np.argsort(
        sat.cstart[pc], kind="stable")])])
    # data moved by the path's downlinks, by end and by end rank
    order = np.argsort(sat.dend[j], kind="stable")
    de = sat.dend[j][order]
    m_cum = np.concatenate([[0.0], np.cumsum(moved[order])])
    added = a_cum[np.searchsorted(st, sat.cs, side="right")]
    left = m_cum[np.searchsorted(de, sat.cs, side="right")]
    g_mu = sat.cap - sat.init - added + left
    by_rank = np.zeros(sat.dl.size)
    by_rank[sat.end_rank[j]] = moved
    moved_upto = np.cumsum(by_rank)
    before = a_cum[np.searchsorted(st, sat.de, side="left")]
    g_nu = sat.init + before - moved_upto
    return g_mu, g_nu


def fill_and_fly(instance: Instance, plan: Plan, w: NDArray
                 ) -> Plan | None:
    """``plan``'s collects with the gaps filled
    (:func:`~tasking_opt.solvers.heuristics.local_search.fill_gaps`) and
    flown by :func:`~tasking_opt.solvers.downlinks.schedule_downlinks`;
    ``None`` unless that is feasible."""
    order = np.argsort(instance.chain_start[plan.collects], kind="stable")
    filled = fill_gaps(instance, plan.collects[order], w)
    flown = schedule_downlinks(instance, Plan(filled))
    return flown if is_feasible(flown, instance) else None
