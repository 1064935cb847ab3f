"""The ``direct`` method: one MILP over the day, after a Lagrangian bound.

1. The Lagrangian dual of the target rows (a share of the budget): a bound
   valid for every objective, and filled paths that may beat the warm
   start. On small dense days that do not split (:func:`_colgen_day`)
   column generation takes the dual on from the subgradient's
   multipliers, pricing by the ng chain, to ``min L`` of that relaxation
   where it converges in time, and a MILP over its columns' collects
   looks for a better start. Where the warm start meets the bound it is
   proven: no MILP. Where it does not, reduced-cost fixing with ng
   bounds through each collect (:func:`ng_fixing`) leaves the MILP of
   step 3 only the collects a better plan can use.
2. Where the conflict graph splits the day (:mod:`.components`), one MILP
   per component; the time left after them goes to target moves
   (:mod:`.target_moves`) and ejection kicks on the unproven components.
3. Else one MILP over the whole day with the chosen front end, from the
   warm start; where HiGHS could not even finish its root in the time
   left, ejection kicks instead. The bound reported is the least of
   HiGHS's, the trivial one and the Lagrangian one.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from ....evaluate import is_feasible
from ....exceptions import SolverError
from ....instance import Instance
from ....plan import Plan
from ...base import (
    SolutionStatus,
    Termination,
    Timer,
    collect_weights,
    target_best,
    trivial_bound,
)
from ...paths.colgen import exact_blocks, seeded_column_generation
from ...paths.lagrangian import (
    Multipliers,
    lagrangian_bound,
    merged,
    ng_subgradient,
)
from ...paths.ngchains import NgChains
from ...paths.ngvalues import NgPathValues
from ...paths.values import PATH_S_PER_COLLECT, VALUE_TOL, PathValues, meets
from ..backends.highs import EXIT_S, FEASIBILITY_JUMP_S_PER_NONZERO, HighsOutcome
from ..backends.select import pick_engine, solve_model
from ..formulations.build import Built, build
from ..options import MilpOptions
from .components import (
    ComponentSettings,
    Split,
    solve_components,
    unfit_targets,
)
from .day import Day
from .fixing import kept_at
from .target_moves import target_lns

__all__ = [
    "COLGEN_MAX_COLLECTS", "ROOT_S_PER_NONZERO", "SPLIT_POLISH_SHARE",
    "column_dual", "columns_milp", "kicks_instead", "lagrangian_dual",
    "ng_fixing", "one_model_engine", "polish_focus", "real_split",
    "solve_direct",
]

#: Share of the budget (at most LAGRANGIAN_MAX_S) for the Lagrangian dual.
LAGRANGIAN_SHARE = 0.05
LAGRANGIAN_MAX_S = 30.0
#: The ng relaxation goes on from the dual's multipliers (for this share
#: of the time left) while the warm start is more than NG_DIRECT_GAP
#: below the bound and the bound that far below the trivial one: there the
#: relaxation binds and its gap-filled paths are better starts.
NG_DIRECT_GAP = 0.02
NG_DIRECT_SHARE = 0.25
#: Column generation follows the subgradient on days of at most this many
#: collects that do not split into conflict components (its master LP and
#: ng pricing then take seconds: 3-5 s to converge on the dense
#: 60-target, 1,400-collect days), for this share of the time left, at
#: most COLGEN_MAX_S (where it does not converge, HiGHS gets the rest).
COLGEN_MAX_COLLECTS = 5_000
COLGEN_SHARE = 0.3
COLGEN_MAX_S = 10.0
#: ... and at least this many conflict pairs per collect, where they are
#: known (the dense 60-target days have 32-41; a 150-target, 4-hour
#: synthetic day with 11 is proven by its component MILPs in 1.6 s, and
#: column generation first made that 7.4 s).
COLGEN_MIN_PAIRS_PER_COLLECT = 20.0
#: Labels per collect of its ng pricing: with the ng chain's default 8 the
#: catch-all labels' paths left the master at 312.56-312.6 on the dense
#: seed-1 day, with 16 it meets the optimum 312.4 from every start tried.
COLGEN_LABELS = 16
#: Share of the time left for the MILP over the collects of the master's
#: columns (price-and-branch on collects: about 300 of the 1,200-1,400 on
#: the dense days, where it finds the optimum in 3-4 s).
COLGEN_PLAN_SHARE = 0.3
#: Reduced-cost fixing after column generation hands the MILP the kept
#: collects where it keeps at most this share of the day.
FIX_MAX_KEPT = 0.8
#: Labels of its two ng DPs: twice the pricing's, since the chains that
#: end at a collect (the DP on the reversed day) need more to reach the
#: master's bound (dense seed 0: 339.0 with 16, 336.7 = the master's with
#: 32, which keep 554 of 1,412 collects against 698; 0.2 s either way).
FIX_LABELS = 32
#: Seconds per nonzero one HiGHS thread needs to finish its root (LP and
#: cuts, which call no interrupt callback): with less time left, ejection
#: kicks improve the warm start instead.
ROOT_S_PER_NONZERO = 4e-6
#: Seconds per collect a whole-day model's build takes at the least (it
#: calls no clock): with less time left the warm start is kicked instead.
BUILD_S_PER_COLLECT = 1e-4
#: ... and seconds per transition entry (the conflicts the rows cover
#: follow them): 8.7 s for the 1.09 million entries of a 86,878-collect
#: fleet day, more than 8 minutes and 22 GB (stopped) for the 75.8
#: million of the 736,373-collect benchmark fleet day.
BUILD_S_PER_ENTRY = 8e-6
#: Polish share of the warm start where the day splits for real: each
#: component's first MILP starts cold, so the polish is only the floor.
SPLIT_POLISH_SHARE = 0.05
#: A split is real when no component holds more than this share of the
#: targets (one giant component is solved like one MILP).
SPLIT_MAX_SHARE = 0.8
#: Target moves after the component MILPs: region sizes (collects) of
#: their passes, each neighbourhood's limit (s) and the share of the
#: time limit kept for them.
TARGET_MOVE_REGIONS = (150, 600, 1500)
TARGET_MOVE_SUB_S = 4.0
TARGET_MOVE_SHARE = 0.2


def real_split(instance: Instance, split: Split) -> bool:
    """Whether the day splits for real: two or more components of several
    targets, none with more than :data:`SPLIT_MAX_SHARE` of the targets."""
    n, label, _ = split
    if n <= 1:
        return False
    have = np.unique(instance.collects.target)
    size = np.bincount(label[have], minlength=n)
    return bool(int((size > 1).sum()) >= 2
                and size.max() <= SPLIT_MAX_SHARE * have.shape[0])


def polish_focus(
    instance: Instance, split: Split, time_limit: float,
) -> NDArray[np.bool_] | None:
    """Targets of the components too big for a MILP in ``time_limit`` s
    (None: every one fits): where the day splits for real, the warm
    start's polish works on these only."""
    return unfit_targets(
        instance, split.label, split.count, split.pairs,
        ROOT_S_PER_NONZERO + FEASIBILITY_JUMP_S_PER_NONZERO, time_limit)


def lagrangian_dual(
    instance: Instance, w: NDArray[np.float64], lower: float,
    time_limit: float, ng_time: float = 0.0, deadline: float | None = None,
) -> Multipliers:
    """The Lagrangian dual of the target rows within ``time_limit`` s.

    Subgradient from the trivial bound's multipliers (every target at its
    best weight ``w``), Polyak steps aimed at ``lower`` (the warm start's
    value), no gap filling (in the few seconds direct gives the dual the
    fills cost steps). Where the bound is more than :data:`NG_DIRECT_GAP`
    above ``lower`` and below the trivial bound, the ng relaxation goes on
    from those multipliers for ``ng_time`` s, its gap filling stopping
    at ``deadline`` (:func:`time.monotonic`, the caller's) at the latest.
    """
    tgt = instance.collects.target.astype(np.int64)
    wmax = target_best(tgt, w, instance.num_targets)
    lag = lagrangian_bound(
        instance, w, lower=lower, iterations=100_000,
        time_limit=time_limit, lam0=wmax, theta=1.0, patience=10,
        fill=False,
    )
    lower = max(lower, lag.plan_value)
    trivial = float(wmax.sum())
    if (ng_time > 0 and lag.bound - lower > NG_DIRECT_GAP * abs(lag.bound)
            and lag.bound < trivial - NG_DIRECT_GAP * abs(trivial)):
        lag = merged(lag, ng_subgradient(instance, PathValues(instance), w,
                                         lag.lam, lower, ng_time,
                                         deadline=deadline))
    return lag


def column_dual(
    instance: Instance, w: NDArray[np.float64], lag: Multipliers,
    plan: Plan | None, time_limit: float,
) -> tuple[Multipliers, dict[str, object], NDArray[np.int64]]:
    """Column generation on the Lagrangian dual from ``lag``'s multipliers
    (:func:`~...paths.colgen.seeded_column_generation`, ng pricing): the
    better of the two bounds, the certificate's summary and the collects
    of the master's columns.

    Parameters
    ----------
    instance, w
        The day and its collect weights.
    lag
        The subgradient's multipliers and bound.
    plan
        A feasible plan (the master's first column), or None.
    time_limit
        Seconds.

    Returns
    -------
    lag, dual, collects
        ``lag`` with column generation's bound where that is less
        (``source`` then ``"column generation"``); ``dual``: the last
        master LP, the bound, whether the two met, the pricing passes and
        the master's columns; the collects those columns use.
    """
    tgt = instance.collects.target.astype(np.int64)
    blocks = exact_blocks(instance)
    start = (np.zeros(0, dtype=np.int64) if plan is None
             else np.asarray(plan.collects, dtype=np.int64))
    cert, seeded = seeded_column_generation(
        NgChains.of_instance(instance, labels=COLGEN_LABELS).best_path,
        w, tgt, instance.num_targets, blocks, lag.lam, start, time_limit)
    dual: dict[str, object] = {
        "method": "colgen", "blocks": int(blocks.max()) + 1 if blocks.size
        else 0, "lp": round(cert.lp, 6), "bound": round(cert.bound, 6),
        "converged": cert.converged, "iterations": cert.iterations,
        "seed_iterations": seeded, "columns": cert.columns,
        "column_collects": int(cert.collects.size)}
    if cert.bound < lag.bound:
        lag = replace(lag, lam=cert.lam, bound=cert.bound,
                      source="column generation")
    return replace(lag, iterations=lag.iterations + seeded), dual, \
        cert.collects


def columns_milp(
    instance: Instance, opts: MilpOptions, collects: NDArray[np.int64],
    init: Plan | None, bound: float, time_limit: float,
) -> Plan | None:
    """The MILP over ``collects`` (and ``init``'s) from ``init``: the
    column generation master's collects hold near-optimal paths, and
    HiGHS stops once its plan meets ``bound``. The engine is the
    whole-day model's (:func:`one_model_engine`). The plan (None without
    one, or where the scorer refuses it)."""
    idx = np.asarray(collects, dtype=np.int64)
    if init is not None:
        idx = np.union1d(idx, np.asarray(init.collects, dtype=np.int64))
    if idx.size == 0:
        return None
    b = build(instance, opts.formulation, opts.objective, idx)
    out = solve_model(
        one_model_engine(opts, int(idx.size), None), b.model, opts.highs,
        max(time_limit, 0.5),
        b.warm_start(init) if init is not None else None,
        bound - VALUE_TOL * max(1.0, abs(bound)))
    if out.values is None:
        return None
    got = b.plan(out.values)
    return got if is_feasible(got, instance).ok else None


def _colgen_day(instance: Instance, opts: MilpOptions,
                split: Split | None) -> bool:
    """A day for column generation: small and dense, not split for real
    (the component MILPs prove the others fast), solved by HiGHS or
    CP-SAT (the columns' MILP runs on that engine)."""
    n = instance.num_collects
    dense = split is None or (
        not real_split(instance, split)
        and float(split.pairs.sum()) >= COLGEN_MIN_PAIRS_PER_COLLECT * n)
    return (0 < n <= COLGEN_MAX_COLLECTS and dense
            and opts.frontend in ("highs", "cpsat"))


def _colgen_pays(instance: Instance, lag: Multipliers, timer: Timer) -> bool:
    """Whether column generation follows the subgradient on a
    :func:`_colgen_day`: its bound is finite, and there is time for the
    dual's paths and a second more."""
    n = instance.num_collects
    return (math.isfinite(lag.bound)
            and timer.remaining > 1.0 + (
                PATH_S_PER_COLLECT * n if math.isfinite(timer.limit)
                else 0.0))


def _trivial_dual(instance: Instance, w: NDArray[np.float64]) -> Multipliers:
    """The multipliers of the trivial bound (every target at its best
    weight ``w``), no steps taken and no plan."""
    wmax = target_best(instance.collects.target.astype(np.int64), w,
                       instance.num_targets)
    return Multipliers(wmax, float(wmax.sum()), np.zeros(0, dtype=np.int64),
                       -math.inf, 0)


def _lagrangian_details(lag: Multipliers) -> dict[str, float | int]:
    return {"lagrangian_bound": round(lag.bound, 6),
            "lagrangian_iterations": lag.iterations,
            "ng_iterations": lag.ng_iterations}


def kicks_instead(
    instance: Instance, w: NDArray[np.float64], init: Plan, seed: int,
    left: float, lag: Multipliers, bound: float = math.inf,
    focus: NDArray[np.bool_] | None = None,
) -> tuple[Plan, HighsOutcome]:
    """Spend ``left`` s on ejection kicks where HiGHS cannot end its root.

    The kicks follow one seeded sequence; the clock decides only how many
    run, and they stop once the plan meets ``bound`` (or the Lagrangian
    bound). Only the ``focus`` targets' part of the plan is kicked
    (default all). The bound reported is the Lagrangian one; the outcome
    holds no column vector (no model was solved).
    """
    from ...heuristics.local_search import iterated_ejection

    plan = iterated_ejection(
        instance, init, w, kicks=2**31, seed=seed + 1,
        time_limit=max(left - EXIT_S, 0.0), stop_at=min(bound, lag.bound),
        focus=focus)
    val = float(w[plan.collects].sum())
    return plan, HighsOutcome(
        Termination.TIME_LIMIT, SolutionStatus.FEASIBLE, None, val,
        lag.bound, left,
        {"bound_source": lag.source, "highs_skipped": True,
         **_lagrangian_details(lag)})


def solve_direct(
    instance: Instance, opts: MilpOptions, init: Plan | None, timer: Timer,
    split: Split | None = None, cold: bool = False,
) -> tuple[Plan | None, HighsOutcome]:
    """The ``direct`` method (see the module docstring).

    Parameters
    ----------
    instance, opts
        The instance and the options.
    init
        Warm-start plan (or None).
    timer
        The solve's clock.
    split
        :func:`~.components.target_components` (None: one MILP).
    cold
        The split is real (:func:`real_split`): each component's first
        MILP starts without the warm start.

    Returns
    -------
    plan, outcome
        The plan (None if the backend found none and there was no start)
        and what the run ended with, its bound and details.
    """
    w = collect_weights(instance, opts.objective)
    inc = float(w[init.collects].sum()) if init is not None else 0.0
    colgen = _colgen_day(instance, opts, split)
    if math.isfinite(timer.limit) and (
            timer.remaining < PATH_S_PER_COLLECT * instance.num_collects):
        # no time for the dual's paths: the trivial bound
        lag = _trivial_dual(instance, w)
    else:
        # column generation prices by the ng chain itself: its days skip
        # the ng subgradient (a quarter of the time left for a bound
        # the master passes in its first seconds)
        lag = lagrangian_dual(instance, w, inc, min(
            LAGRANGIAN_SHARE * timer.remaining, LAGRANGIAN_MAX_S),
            0.0 if colgen else NG_DIRECT_SHARE * timer.remaining,
            timer.deadline())
    dual = None
    if colgen and not (init is not None and meets(
            max(inc, lag.plan_value), lag.bound)) and _colgen_pays(
            instance, lag, timer):
        lag, dual, used = column_dual(instance, w, lag, init, min(
            COLGEN_SHARE * timer.remaining, COLGEN_MAX_S))
        got = columns_milp(instance, opts, used, init, lag.bound,
                           COLGEN_PLAN_SHARE * timer.remaining)
        value = float(w[got.collects].sum()) if got is not None else 0.0
        dual["plan_value"] = round(value, 6)
        if got is not None and value > lag.plan_value + 1e-9:
            lag = replace(lag, plan=np.asarray(got.collects,
                                               dtype=np.int64),
                          plan_value=value)
    if lag.plan_value > inc + 1e-9:
        # a filled Lagrangian path (or the columns' plan) beats the
        # heuristics: start there
        init, inc = Plan(lag.plan), lag.plan_value
    if init is not None and meets(inc, lag.bound):
        # the warm start meets the Lagrangian bound: proven, no MILP
        plan, out = init, HighsOutcome(
            Termination.OPTIMAL, SolutionStatus.OPTIMAL, None, inc, inc,
            timer.elapsed,
            {"bound_source": lag.source, **_lagrangian_details(lag)})
    elif split is not None and split[0] > 1:
        plan, out = _by_components(instance, opts, init, timer, w, lag,
                                   split, cold)
    else:
        pairs = int(split.pairs.sum()) if split is not None else None
        kept = None
        if dual is not None and init is not None:
            kept, dual["fixing"] = ng_fixing(instance, w, lag, init)
        if kept is not None:
            # HiGHS under engine=auto: on the kept collects of dense seed
            # 0 it proves the optimum at its root (25 s in all), where
            # CP-SAT's eight workers did not in two runs of 30 s
            pairs = None
        plan, out = _one_milp(instance, opts, init, timer, w, lag, pairs,
                              kept)
    if dual is not None:
        out.details["dual"] = dual
    return plan, out


def ng_fixing(
    instance: Instance, w: NDArray[np.float64], lag: Multipliers, plan: Plan,
) -> tuple[NDArray[np.int64] | None, dict[str, object]]:
    """Reduced-cost fixing at ``lag``'s multipliers with ng bounds on the
    plans through each collect (:class:`~...paths.ngvalues.NgPathValues`).

    Every plan better than ``plan`` uses only collects whose bound is
    above ``plan``'s value, so the MILP over those (and ``plan``'s, its
    warm start) decides the day: its optimum, and any bound of it, hold
    for the whole day. At column generation's multipliers the plain
    chains' bounds fix nothing on the dense days; the ng ones fix about
    half of the collects (seed 0 of the dense days: about 650 of 1,412
    kept).

    Returns
    -------
    kept, details
        The collects to keep (sorted; None where fixing keeps more than
        :data:`FIX_MAX_KEPT` of the day or the day cannot be reversed),
        and the number kept, the bound ``L`` of the multipliers and the
        seconds the two DP passes took.
    """
    t0 = time.monotonic()
    pv = NgPathValues.of_instance(instance, labels=FIX_LABELS)
    if pv is None:
        return None, {"kept": None, "reason": "no reversed day"}
    tgt = instance.collects.target.astype(np.int64)
    ub, bound = pv.upper_bounds(w, tgt, lag.lam)
    inc = float(w[plan.collects].sum())
    kept = np.flatnonzero(kept_at(
        ub, inc, VALUE_TOL * max(1.0, abs(inc)),
        np.asarray(plan.collects, dtype=np.int64))).astype(np.int64)
    details: dict[str, object] = {
        "kept": int(kept.size), "bound": round(bound, 6),
        "seconds": round(time.monotonic() - t0, 3)}
    if kept.size > FIX_MAX_KEPT * instance.num_collects:
        return None, details
    return kept, details


def one_model_engine(opts: MilpOptions, collects: int,
                     pairs: int | None) -> str:
    """What solves a whole day's one model: the front end, or with the
    highs front end the engine ``opts.engine`` picks for a day of
    ``collects`` collects and ``pairs`` conflict pairs."""
    if opts.frontend != "highs":
        return opts.frontend
    return pick_engine(opts.engine, collects, pairs)


def _one_milp(
    instance: Instance, opts: MilpOptions, init: Plan | None, timer: Timer,
    w: NDArray[np.float64], lag: Multipliers, pairs: int | None = None,
    kept: NDArray[np.int64] | None = None,
) -> tuple[Plan | None, HighsOutcome]:
    """One MILP over the whole day (or kicks, where its root cannot end).

    With the highs front end, ``opts.engine`` picks HiGHS or CP-SAT by
    the day's size and its ``pairs`` conflict pairs
    (:func:`~..backends.select.pick_engine`). ``kept``: the collects
    :func:`ng_fixing` kept (holding ``init``'s), over which the MILP
    decides the day.
    """
    if init is not None and timer.remaining < max(
            BUILD_S_PER_COLLECT * instance.num_collects,
            BUILD_S_PER_ENTRY * instance.transitions.num_entries):
        # not even the model's build fits in the time left
        return kicks_instead(instance, w, init, opts.highs.seed,
                             max(timer.remaining, 0.0), lag)
    b = build(instance, opts.formulation, opts.objective, kept)
    build_s = timer.elapsed
    left = timer.remaining
    if left <= 0:
        left = 0.01
    if init is not None and (
            left < ROOT_S_PER_NONZERO * b.model.matrix().nnz):
        plan, out = kicks_instead(instance, w, init, opts.highs.seed, left,
                                  lag)
        out.details["build_s"] = round(build_s, 3)
        return plan, out
    warm = b.warm_start(init) if init is not None else None
    left = max(timer.remaining, 0.01)  # the warm start took time too
    frontend = one_model_engine(opts, instance.num_collects, pairs)
    # a plan that meets the Lagrangian bound is proven: HiGHS stops there
    stop_at = (lag.bound - VALUE_TOL * max(1.0, abs(lag.bound))
               if math.isfinite(lag.bound) else None)
    out = solve_model(frontend, b.model, opts.highs, left, warm, stop_at)
    out.details["build_s"] = round(build_s, 3)
    out.details["engine"] = frontend
    if kept is not None:
        out.details["fixing_collects"] = int(kept.size)
    out.details.update(_lagrangian_details(lag))
    plan = _backend_plan(instance, b, out, w, init)
    _choose_bound(out, trivial_bound(instance, opts.objective), lag)
    if out.termination == Termination.INFEASIBLE:
        raise SolverError("MILP reported infeasible (model bug)")
    if (plan is not None and out.termination != Termination.OPTIMAL
            and out.bound is not None
            and meets(float(w[plan.collects].sum()), out.bound)):
        # the plan meets the bound (the Lagrangian one where HiGHS stopped
        # on reaching it): proven
        out.termination, out.status = (Termination.OPTIMAL,
                                       SolutionStatus.OPTIMAL)
    return plan, out


def _backend_plan(
    instance: Instance, b: Built, out: HighsOutcome,
    w: NDArray[np.float64], init: Plan | None,
) -> Plan | None:
    """The backend's plan, or the warm start where that is better.

    A backend stopped by its limit, or one whose status is inaccurate
    (cvxpy's ``optimal_inaccurate``), can hand back a vector worth less
    than the start it was given, or not feasible at all: the result is
    never worse than the warm start.
    """
    plan = b.plan(out.values) if out.values is not None else None
    if plan is not None and not is_feasible(plan, instance).ok:
        plan = None
        out.details["backend_plan"] = "infeasible (warm start kept)"
    if init is None:
        return plan
    if plan is None or (float(w[plan.collects].sum())
                        < float(w[init.collects].sum()) - 1e-9):
        if plan is not None:
            out.details["backend_plan"] = "worse than the warm start (kept)"
        plan = init
        out.objective = float(w[init.collects].sum())
        if out.termination == Termination.OPTIMAL:
            # a proof for a worse plan does not hold: the start is better
            out.termination = Termination.UNKNOWN
            out.bound = None
        out.status = SolutionStatus.FEASIBLE
    return plan


def _choose_bound(out: HighsOutcome, trivial: float,
                  lag: Multipliers) -> None:
    """Set ``out.bound`` to the least valid bound and name its source."""
    if out.bound is None or not math.isfinite(out.bound) or (
            out.bound > trivial):
        # HiGHS stopped before its root LP (its dual bound is then the sum
        # of all positive costs): every target at its best is better
        out.bound = trivial
        out.details["bound_source"] = "targets"
    else:
        out.bound = float(out.bound)
        out.details["bound_source"] = "highs"
    if lag.bound < out.bound and out.termination != Termination.OPTIMAL:
        # valid for every plan (weak duality), tighter than HiGHS's
        out.bound = lag.bound
        out.details["bound_source"] = lag.source


def _target_moves(
    instance: Instance, opts: MilpOptions, plan: Plan, timer: Timer,
    bound: float, focus: NDArray[np.bool_] | None,
) -> tuple[Plan, int]:
    """Target LNS on the ``focus`` targets until the plan meets ``bound``,
    the passes end or half the time left is spent (the rest goes to
    kicks)."""
    day = Day(instance, opts.objective, opts.formulation, opts.highs,
              engine=opts.window_engine)
    got, moved = target_lns(
        day, np.asarray(plan.collects, dtype=np.int64), timer,
        timer.elapsed + 0.5 * (timer.remaining - EXIT_S),
        sizes=TARGET_MOVE_REGIONS,
        sub_time=TARGET_MOVE_SUB_S, focus=focus, stop_at=bound)
    return Plan(got), moved


def _by_components(
    instance: Instance, opts: MilpOptions, init: Plan | None, timer: Timer,
    w: NDArray[np.float64], lag: Multipliers, split: Split, cold: bool,
) -> tuple[Plan, HighsOutcome]:
    """One MILP per conflict component; ``cold``: their first runs start
    without the warm start. The time they leave goes to target moves,
    then kicks, on the components not proven."""
    finite = math.isfinite(opts.time_limit)
    settings = ComponentSettings(
        opts.formulation, opts.objective, opts.highs,
        ROOT_S_PER_NONZERO + FEASIBILITY_JUMP_S_PER_NONZERO,
        cold_first=cold, engine=opts.engine,
        # with no limit every component is solved to the end
        reserve=(TARGET_MOVE_SHARE * opts.time_limit
                 if init is not None and finite else 0.0))
    co = solve_components(instance, split, w, init, settings, timer)
    plan, bound, details = co.plan, co.bound, co.details
    # moves and kicks fill the time a limit leaves (with none, the
    # components ran to their end)
    if (co.termination == Termination.TIME_LIMIT and init is not None
            and finite and timer.remaining > 2 * EXIT_S):
        t0 = timer.elapsed
        plan, moved = _target_moves(instance, opts, plan, timer, bound,
                                    co.open_targets)
        details["target_moves"] = moved
        details["target_moves_s"] = round(timer.elapsed - t0, 3)
        if timer.remaining > 2 * EXIT_S and not meets(
                w[plan.collects].sum(), bound):
            plan, _ = kicks_instead(instance, w, plan, opts.highs.seed,
                                    timer.remaining, lag, bound,
                                    co.open_targets)
            details["kicks"] = True
    term, status = co.termination, co.status
    if lag.bound < bound and term != Termination.OPTIMAL:
        bound = lag.bound
        details["bound_source"] = lag.source
    details.update(_lagrangian_details(lag))
    value = float(w[plan.collects].sum())
    if term != Termination.OPTIMAL and meets(value, bound):
        # the moves or kicks met the (summed) bound: proven
        term, status = Termination.OPTIMAL, SolutionStatus.OPTIMAL
    return plan, HighsOutcome(term, status, None, value, bound,
                              timer.elapsed, details)
