"""Lagrangian variable fixing: prove that most collects cannot help.

Dualising the at-most-one-per-target rows with multipliers ``lam >= 0``
leaves a longest path over the transition DAG (an integral polytope), so

    L(lam) = sum_t lam_t + max_path sum_{c in path} (w_c - lam_t(c)) >= OPT.

The same relaxation bounds every plan that *uses* a given collect ``a``:
with ``f(a)`` the best modified value of a sequence ending at ``a`` and
``g(a)`` of one starting at ``a`` (both computed in one pass each,
:mod:`.paths`),

    UB(a) = f(a) + g(a) - (w_a - lam_t(a)) + sum_t lam_t.

The modified weights are *not* clipped at 0: the network leaves out
transitions into a window of the collect's own target (no plan uses them),
so a relaxed path cannot always skip a collect, and clipping would weaken
``L`` (measured: 100 targets, LP duals, 100.5 clipped against the LP's
99.8 unclipped). If ``UB(a) <= T`` no plan worth more than ``T`` uses
``a``. Hence, for the kept set ``K_T = {a : UB(a) > T}``,

    OPT <= max(T, OPT(K_T)),   and OPT = OPT(K_T) once OPT(K_T) >= T,

where ``OPT(K_T)`` is the MILP over ``K_T`` only (either formulation, on
the exact transitions restricted to ``K_T``). With ``T`` = the incumbent
value ``z`` this is reduced-cost fixing: every plan better than ``z`` lies
in ``K_z``, and the reduced MILP decides the instance. Levels ``T > z``
with a small ``K_T`` are solved first where they exist (each proven one
lowers the bound to ``T``). A better incumbent fixes more, so while
``K_z`` is too large, :func:`solve_lagrangian_fixing` improves the
incumbent by LNS over ``K_z`` (time windows, then target moves) and
re-fixes.

The multipliers come from projected subgradient steps with Polyak's rule
(target: the incumbent), every iterate's path repaired into a plan, or
from the target-row duals of the flow LP (:func:`lp_multipliers`).
The scenario objective has the expected objective's weights (one collect
per target, ``p`` the scenario mean), so the same bounds hold for it.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ....instance import Instance
from ....plan import Plan
from ...base import (
    SolutionStatus,
    SolveParams,
    Termination,
    Timer,
    collect_weights,
)
from ...paths.lagrangian import ng_subgradient, subgradient
from ...paths.values import VALUE_TOL, PathValues
from ..backends.highs import solve_highs
from ..formulations.build import build

__all__ = [
    "Fixed",
    "collect_upper_bounds",
    "fixing_threshold",
    "lp_multipliers",
    "solve_lagrangian_fixing",
    "subgradient",
]

log = logging.getLogger("tasking_opt")

# A reduced MILP with more rows is not tried: HiGHS's presolve on the 2.3 M
# pair rows of the engine-made 600-target day takes ~110 s and overruns a
# 120-s limit by as much (measured: 231 s wall); LNS goes on instead.
MAX_ROWS = 1_000_000
# Days with more survivors than ``fix_collects`` and at most this many
# collects first give HiGHS this share of the time on the whole day's
# clique model: its feasibility jump found 3504.8 on the synthetic
# 5,000-target day in 92 s, where 600 s of LNS had reached 3475.9.
HARVEST_MAX_COLLECTS = 200_000
HARVEST_SHARE = 0.3
# share of the time left that the ng stage gets when fixing leaves too
# many collects for one MILP (0: HiGHS's whole-day heuristics instead)
NG_SHARE = 0.5


def collect_upper_bounds(
    pv: PathValues,
    w: NDArray[np.float64],
    tgt: NDArray[np.int64],
    lam: NDArray[np.float64],
) -> tuple[NDArray[np.float64], float]:
    """``UB(a)`` for every collect, and ``L(lam)``.

    Parameters
    ----------
    pv, w, tgt
        As for :func:`subgradient`.
    lam
        ``(num_targets,)`` multipliers, ``>= 0``.

    Returns
    -------
    ub, bound
        ``ub[a]`` bounds the value of every plan that uses collect ``a``;
        ``bound`` bounds every plan.
    """
    wr = w - lam[tgt]
    f, g, val, _ = pv.values(wr)
    s = float(lam.sum())
    assert g is not None
    return f + g - wr + s, val + s


def fixing_threshold(
    ub: NDArray[np.float64], lower: float, max_collects: int, tol: float
) -> float:
    """Lowest level ``T >= lower`` whose kept set ``{ub > T}`` is small.

    Parameters
    ----------
    ub
        Collect upper bounds.
    lower
        The exact fixing level (incumbent value less the tolerance).
    max_collects
        Largest kept set wanted.
    tol
        Bounds closer than this are one tie group: on degenerate days
        (many collects of equal weight) thousands of bounds tie, and a cut
        through a tie would only follow rounding noise.

    Returns
    -------
    float
        ``lower`` if at most ``max_collects`` collects survive it; else
        the lowest level between two tie groups that keeps at most
        ``max_collects`` (at least the top group, even if larger).

    Examples
    --------
    >>> fixing_threshold(np.array([3.0, 2.0, 2.0, 1.0]), 0.5, 3, 1e-9)
    1.5
    """
    above = ub[ub > lower]
    if above.size <= max_collects:
        return lower
    u = np.sort(above)[::-1]
    brk = np.flatnonzero(u[:-1] - u[1:] > tol) + 1  # first of each group
    if brk.size == 0:
        return lower
    ok = np.flatnonzero(brk <= max_collects)
    j = int(ok[-1]) if ok.size else 0
    return float(u[brk[j]] + 0.5 * (u[brk[j] - 1] - u[brk[j]]))


def lp_multipliers(
    instance: Instance,
    time_limit: float,
    threads: int | None = None,
) -> NDArray[np.float64] | None:
    """Target-row duals of the flow LP (IPM, no crossover), or None.

    The flow LP is the Lagrangian dual over the path polytope, so its
    target-row duals minimise ``L``: the best multipliers there are, where
    the LP solves in time (synthetic 1200-target day: ~35 s; engine-made
    days: not within minutes). Weights are reward x p (``expected``; the
    ``scenario`` objective has the same weights).
    """
    from ..backends.highs import _highs

    b = build(instance, "flow", "expected")
    h = _highs(b.model, relax=True)
    h.setOptionValue("solver", "ipm")
    h.setOptionValue("run_crossover", "off")
    h.setOptionValue("time_limit", max(float(time_limit), 0.5))
    if threads is not None:
        h.setOptionValue("threads", int(threads))
    h.run()
    import highspy

    if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
        return None
    rows = next(r for r in b.model.rows if r.name == "one_per_target")
    dual = np.asarray(h.getSolution().row_dual)[
        rows.offset: rows.offset + rows.size
    ]
    t, cnt = np.unique(b.ls.target, return_counts=True)
    lam = np.zeros(instance.num_targets)
    # a maximisation's <= rows have duals of one sign; HiGHS reports them
    # as the objective's sensitivity, so take the magnitude
    lam[t[cnt > 1]] = np.maximum(dual, 0.0)
    return lam


def _harvest(
    instance: Instance, kind: str, params: SolveParams, o: dict[str, Any],
    time_limit: float,
) -> tuple[NDArray[np.int64] | None, float | None]:
    """Best plan HiGHS finds on the whole day's clique model in time, and
    its bound (None without one)."""
    b = build(instance, "clique", kind)
    # no warm start: feasibility jump then starts from scratch. From the
    # 3475.9 start it found nothing better on the synthetic 5,000-target
    # day (33 s); from scratch it found 3504.8 (92 s). The caller keeps
    # the better of the two plans.
    out = solve_highs(
        b.model, time_limit=max(time_limit, 0.5), gap=params.gap,
        threads=params.threads, seed=params.seed, verbose=params.verbose,
        presolve=o["presolve"],
    )
    hb = out.bound if out.termination != Termination.OPTIMAL else out.objective
    if out.values is None:
        return None, hb
    return b.plan(out.values).collects, hb


@dataclass
class Fixed:
    """Outcome of :func:`solve_lagrangian_fixing`."""

    plan: Plan
    termination: Termination
    status: SolutionStatus
    bound: float
    details: dict[str, Any] = field(default_factory=dict)


def _kept(ub: NDArray, inc: float, tol: float, plan: NDArray) -> NDArray:
    """Exact fixing at the incumbent: survivors, incumbent included."""
    keep = ub > inc - tol
    keep[plan] = True  # a warm start for the reduced MILP, worth inc
    return keep


def solve_lagrangian_fixing(
    instance: Instance,
    params: SolveParams,
    init: Plan | None,
    timer: Timer,
) -> Fixed:
    """Multipliers, fixing, and an exact MILP over the surviving collects.

    1. Multipliers by subgradient (a share of the budget), each path also
       repaired into a plan.
    2. Exact fixing at the incumbent ``z``: keep ``K = {a : UB(a) > z}``
       (less a rounding tolerance) and the incumbent's collects.
    3. If ``|K| <= fix_collects``: the MILP over ``K`` (formulation
       option), warm-started with the incumbent, with all the time left.
       Every plan worth more than ``z`` lies in ``K``, so its optimum is
       the instance's: ``OPTIMAL`` when HiGHS proves it; otherwise the
       bound is ``max(z, reduced bound)`` capped by ``L``.
    4. Else improve the incumbent by LNS over ``K`` only (a better ``z``
       fixes more), a few more subgradient steps aimed at it, and repeat.

    Parameters
    ----------
    instance
        The instance.
    params
        Common options and the ``milp`` options (``objective``,
        ``formulation`` of the reduced MILP, ``fix_iterations``,
        ``fix_collects``, ``block``).
    init
        A feasible plan to start from (or None).
    timer
        The solve's clock.

    Returns
    -------
    Fixed
        Best plan; ``OPTIMAL`` only when it is proven; ``bound`` always
        valid.
    """
    from .decompose import _Day, lns, target_lns

    # LNS neighbourhoods are small: pairwise or clique rows by default
    # (the flow model's LP is too slow to re-solve many times)
    lns_form = params.options.get("lns_formulation") or (
        "clique" if params.options["formulation"] in ("clique", "strong")
        else "pairwise")
    lns_params = replace(
        params, options={**params.options, "formulation": lns_form}
    )

    o = params.options
    kind = o["objective"]
    w = collect_weights(instance, kind)
    tgt = instance.collects.target.astype(np.int64)
    nt = instance.num_targets
    n = instance.num_collects
    limit = params.time_limit if math.isfinite(params.time_limit) else 600.0
    plan = (np.zeros(0, dtype=np.int64) if init is None
            else np.asarray(init.collects, dtype=np.int64))
    inc = float(w[plan].sum()) if plan.size else 0.0
    details: dict[str, Any] = {"start_value": inc}
    pv = PathValues(instance)
    details["path_build_s"] = round(timer.elapsed, 3)
    lam0 = None
    if o["fix_multipliers"] == "lp":
        lam0 = lp_multipliers(instance, 0.4 * limit, params.threads)
        details["lp_multipliers"] = lam0 is not None
        details["lp_s"] = round(timer.elapsed, 3)
    mult = subgradient(
        pv, w, tgt, nt, inc, iterations=int(o["fix_iterations"]),
        # 10 %: on the days measured fixing is decided by the incumbent
        # more than by the last digits of L, and the exact MILP needs the
        # time (synthetic 1200 targets: pairwise ~45-55 s under load)
        time_limit=0.1 * limit, lam0=lam0,
        theta=1.0 if lam0 is None else 0.05, instance=instance,
    )
    its = mult.iterations
    if mult.plan_value > inc + 1e-9:
        plan, inc = mult.plan, mult.plan_value
    lam = mult.lam
    ub, L = collect_upper_bounds(pv, w, tgt, lam)
    bound = min(L, mult.bound)
    tol = VALUE_TOL * max(1.0, abs(bound))
    keep = _kept(ub, inc, tol, plan)
    too_many = int(keep.sum()) > int(o["fix_collects"])
    if too_many and NG_SHARE > 0:
        # too many survivors for one exact MILP: the ng relaxation (chains
        # that remember the open windows they visited) from the converged
        # multipliers, for a tighter bound and, repaired, better plans
        # (synthetic 5,000-target day, 600 s: 3512.8 / 3749.0 against
        # 3518.5 / 3788.6 with HiGHS's whole-day heuristics here instead)
        ngm = ng_subgradient(instance, pv, w, lam, inc,
                             NG_SHARE * timer.remaining)
        its += ngm.iterations
        details.update(ng_bound=ngm.bound, ng_iterations=ngm.iterations,
                       ng_s=round(timer.elapsed, 3))
        if ngm.plan_value > inc + 1e-9:
            plan, inc = ngm.plan, ngm.plan_value
            details["ng_value"] = inc
            keep = _kept(ub, inc, tol, plan)
        bound = min(bound, ngm.bound)
    elif too_many and n <= HARVEST_MAX_COLLECTS:
        # the ng stage off: let HiGHS's heuristics (feasibility jump
        # first) improve the start on the whole day's clique model before
        # the LNS rounds
        got, hb = _harvest(instance, kind, params, o,
                           HARVEST_SHARE * timer.remaining)
        details["harvest_s"] = round(timer.elapsed, 3)
        if got is not None and float(w[got].sum()) > inc + 1e-12:
            plan, inc = got, float(w[got].sum())
            details["harvest_value"] = inc
            keep = _kept(ub, inc, tol, plan)
        if hb is not None:  # HiGHS's bound holds for the whole day
            bound = min(bound, max(hb, inc))
    details["lagrangian_bound"] = bound
    details["multiplier_s"] = round(timer.elapsed, 3)
    details["kept_first"] = int(keep.sum())
    cap = int(o["fix_collects"])
    level_cap = min(cap, int(o["fix_level_collects"]))
    term, status = Termination.TIME_LIMIT, SolutionStatus.FEASIBLE
    rounds = 0
    levels: list[dict[str, Any]] = []
    levelling = True
    reduced: dict[str, Any] = {}

    def reduced_milp(keep: NDArray, until: float) -> tuple[Any, int]:
        """MILP over ``keep`` (and the incumbent) until ``until`` s."""
        nonlocal plan, inc
        idx = np.flatnonzero(keep).astype(np.int64)
        b = build(instance, o["formulation"], kind, idx)
        if b.model.num_rows > MAX_ROWS:
            return None, int(idx.size)
        # the build counts against the budget (2.3 M pair rows on a dense
        # engine-made day take seconds)
        tl = min(until, params.time_limit) - timer.elapsed
        out = solve_highs(
            b.model, time_limit=max(tl, 0.5), gap=params.gap,
            threads=params.threads, seed=params.seed,
            verbose=params.verbose, warm_start=b.warm_start(Plan(plan)),
            presolve=o["presolve"],
        )
        if out.values is not None:
            got = b.plan(out.values).collects
            if float(w[got].sum()) > inc + 1e-12:
                plan, inc = got, float(w[got].sum())
        return out, int(idx.size)

    while bound - inc > tol:
        left = timer.remaining
        if left <= 0.5:
            break
        keep = _kept(ub, inc, tol, plan)
        n_exact = int(keep.sum())
        if levelling and n_exact > level_cap:
            T = fixing_threshold(ub, inc - tol, level_cap, 10 * tol)
            lk = ub > T
            # a level is worth a MILP only if it is small: on degenerate
            # days the top tie group alone can hold most collects
            if inc - tol < T and int(lk.sum()) <= level_cap:
                # a level above the incumbent: plans worth more than T use
                # only K_T; if the MILP over K_T proves a value >= T, it is
                # the optimum, else OPT <= T
                lk[plan] = True
                out, k = reduced_milp(lk, timer.elapsed + 0.25 * left)
                if out is None:
                    levelling = False
                    continue
                rb = out.bound if out.bound is not None else math.inf
                if out.termination == Termination.OPTIMAL:
                    rb = inc
                bound = min(bound, max(T + tol, rb))
                levels.append({"level": T, "collects": k,
                               "highs_status": out.details["highs_status"],
                               "value": inc, "bound": bound,
                               "at_s": round(timer.elapsed, 2)})
                log.info("lagrangian-fixing: level %.6g, %d collects, "
                         "%s, value %.6g, bound %.6g", T, k,
                         out.details["highs_status"], inc, bound)
                # proven: go lower with twice the collects; not: stop
                # levelling and decide the instance at the incumbent
                level_cap = min(cap, 2 * level_cap)
                levelling = out.termination == Termination.OPTIMAL
                continue
            levelling = False  # no small level: decide at the incumbent
        # the exact MILP whenever it fits (models over MAX_ROWS rows are
        # refused inside: dense engine-made days go on with LNS)
        if n_exact <= cap:
            out, k = reduced_milp(keep, params.time_limit)
            if out is None:
                cap = 0  # too many rows for HiGHS in time: LNS from here
                details["reduced_too_big"] = k
                continue
            reduced = {"collects": k,
                       "highs_status": out.details.get("highs_status"),
                       "rows": out.details.get("rows"),
                       "cols": out.details.get("cols"),
                       "nodes": out.details.get("nodes"),
                       "at_s": round(timer.elapsed, 2)}
            # plans outside K are worth <= inc; inside <= reduced bound
            rb = out.bound if out.bound is not None else math.inf
            if out.termination == Termination.OPTIMAL:
                rb = inc
            bound = min(bound, max(inc, rb))
            break
        # too many survivors: a better incumbent fixes more
        rounds += 1
        # LNS subproblems use pairwise (or clique) rows: HiGHS solves
        # those small MILPs much faster than the flow model (engine-made
        # 600-target day, 60 s: 534.0 proven with pairwise LNS, 528.5 with
        # flow LNS); ``formulation`` is the model of the exact reduced MILP
        day = _Day(instance, kind, lns_params, allowed=keep)
        # the first round leaves most of the time to the exact MILP when
        # one fits; without one, LNS is all there is
        share = 0.25 if n_exact <= cap else 0.5
        end = timer.elapsed + share * left
        new, _ = lns(day, plan, o["block"] * 0.5, timer,
                     timer.elapsed + 0.6 * share * left, params.seed + rounds,
                     collects=o.get("lns_collects"),
                     sub_time=o.get("lns_time"))
        # then move targets imaged below their best to a better pass
        new, moved = target_lns(day, new, timer, end)
        details["target_moves"] = details.get("target_moves", 0) + moved
        nv = float(w[new].sum())
        if nv <= inc + 1e-9 and rounds > 1 and n_exact > cap:
            # LNS is stuck: last try, target moves over wide regions with
            # the time left, then the bound stays the Lagrangian one
            new, moved = target_lns(day, new, timer, limit,
                                    sizes=(3000, 6000), sub_time=20.0)
            details["target_moves"] += moved
            if float(w[new].sum()) > inc + 1e-9:
                plan, inc = new, float(w[new].sum())
            elif rounds >= 8 or timer.remaining < 5.0:
                break
            # else: another round, other LNS offsets (seed + rounds)
        if nv > inc + 1e-9:
            plan, inc = new, nv
        more = subgradient(
            pv, w, tgt, nt, inc, iterations=max(20, its // 4),
            time_limit=0.1 * timer.remaining, lam0=lam, theta=0.1,
            instance=instance,
        )
        its += more.iterations
        if more.plan_value > inc + 1e-9:
            plan, inc = more.plan, more.plan_value
        if more.bound < bound:
            lam, bound = more.lam, more.bound
            ub, L = collect_upper_bounds(pv, w, tgt, lam)
            bound = min(bound, L)
    if bound - inc <= tol:
        # the gap is within rounding of the path values: proven
        term, status = Termination.OPTIMAL, SolutionStatus.OPTIMAL
        bound = inc
    elif bound - inc <= params.gap * max(abs(bound), 1e-9):
        term = Termination.GAP
    details.update(
        subgradient_iterations=its, lns_rounds=rounds, levels=levels,
        reduced=reduced,
        kept=int(keep.sum()), collects=n, value=inc,
    )
    return Fixed(Plan(plan), term, status, float(bound), details)
