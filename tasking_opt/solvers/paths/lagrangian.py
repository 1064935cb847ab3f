"""Lagrangian relaxation of the target rows: bounds, multipliers, plans.

Dualising the at-most-one-per-target rows with multipliers ``lam >= 0``
leaves a longest path on the transition DAG with collect weights
``w_c - lam_t(c)``:

    L(lam) = sum_t lam_t + max_path sum_{c in path} (w_c - lam_t(c)) >= OPT

for *every* ``lam >= 0`` (weak duality), and ``min L`` equals the LP bound
of the flow formulation (the path polytope is integral). Projected
subgradient steps with Polyak's rule drive ``L`` down; each path, with
repeated targets dropped, is also a feasible plan.

:func:`run_subgradient` is the one loop, used by the graph solver's
``lagrangian`` method and by the milp. Its :class:`StepRule` holds what the
two callers tune differently (step factor, stopping tests, where the stall
and time tests sit in a step). :func:`subgradient` runs it on
:class:`~.values.PathValues` (the target-aware no-return chains: entries
into a window of the collect's own target are dropped, so the weights are
not clipped at 0, which would weaken ``L``); :func:`lagrangian_bound` runs
that from ``lam = 0`` for the decompositions and :func:`ng_subgradient` on
the tighter ng relaxation.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...instance import Instance
from ..base import Timer, target_best
from ..heuristics.local_search import fill_gaps
from .chains import repair
from .ngchains import NgChains
from .values import PathValues

__all__ = [
    "FILL_WITHIN", "MILP_RULE", "STALL_STOP", "Multipliers", "PathFn",
    "StepRule", "SubgradientRun", "lagrangian_bound", "merged",
    "ng_subgradient", "run_subgradient", "subgradient",
]

#: longest path for collect weights: ``weights -> (value, collects)``
PathFn = Callable[[NDArray[np.float64]], tuple[float, ArrayLike]]

# Repaired paths within this share of the best plan get their gaps filled:
# filling costs a few path passes, so only near-best paths are worth it.
FILL_WITHIN = 0.05
# Stop once STALL_STOP x patience steps in a row gave no better bound
# (theta has been halved that often: on degenerate days, where most
# collects have p = 1, the dual sits at the trivial bound).
STALL_STOP = 5
# A bound counts as better when it beats the best by this much (times
# max(1, |L|) for a relative rule): rounding noise is no progress.
GAIN_TOL = 1e-12


@dataclass(frozen=True)
class StepRule:
    """Polyak step and stopping tests of :func:`run_subgradient`.

    Attributes
    ----------
    theta
        Initial Polyak factor; the step is ``theta (L - lower) / ||g||^2``.
    patience
        Steps without a better bound before ``theta`` is halved.
    min_theta
        Stop once ``theta`` falls below this.
    gap, gap_floor
        Stop once ``L - lower <= gap * max(gap_floor, L)``.
    relative_gain
        A better bound must beat the best by :data:`GAIN_TOL` times
        ``max(1, |L|)`` (else by :data:`GAIN_TOL`).
    stall_first
        Run the stall test (:data:`STALL_STOP`) at the start of a step,
        which then counts in ``iterations`` without a path; else at the
        end of the step that stalled.
    time_first
        Read the clock before each step (no step runs on an expired
        clock, nor on one with less time left than the longest step so
        far: a step of a 736,373-collect day takes 1-2 s); else after each
        step (at least one step runs).

    Examples
    --------
    >>> StepRule(theta=0.5).patience
    10
    """

    theta: float = 1.0
    patience: int = 10
    min_theta: float = 0.0
    gap: float = 1e-9
    gap_floor: float = 1.0
    relative_gain: bool = True
    stall_first: bool = True
    time_first: bool = False

    def closed(self, bound: float, lower: float) -> bool:
        """The bound is within the gap of the plan value ``lower``.

        Examples
        --------
        >>> StepRule(gap=0.01).closed(100.0, 99.5), StepRule().closed(2, 1)
        (True, False)
        """
        return bound - lower <= self.gap * max(self.gap_floor, bound)

    def gained(self, bound: float, best: float) -> bool:
        """``bound`` improves on ``best`` by more than rounding."""
        scale = max(1.0, abs(bound)) if self.relative_gain else 1.0
        return best - GAIN_TOL * scale > bound


#: the milp's rule: halve theta after 10 stalls, stop below 1e-6 or once
#: the bound meets the plan value up to rounding
MILP_RULE = StepRule(min_theta=1e-6)


@dataclass
class SubgradientRun:
    """What :func:`run_subgradient` found and why it stopped.

    Attributes
    ----------
    lam, bound
        The multipliers with the smallest ``L`` seen, and that ``L``
        (``inf`` if no step ran).
    plan, plan_value
        The best repaired plan and its weight.
    iterations
        Steps begun, including one the stall test ended before its path.
    solves
        Longest paths computed.
    stopped
        ``"iterations"``, ``"time_limit"``, ``"gap"``, ``"converged"``
        (stalled), ``"stationary"`` (zero subgradient) or ``"theta"``.
    lower, upper
        Per path, the best plan value and bound so far (when recorded).
    """

    lam: NDArray[np.float64]
    bound: float
    plan: NDArray[np.int64]
    plan_value: float
    iterations: int = 0
    solves: int = 0
    stopped: str = "iterations"
    lower: list[float] = field(default_factory=list)
    upper: list[float] = field(default_factory=list)


@dataclass
class _State:
    """The loop's moving parts between steps."""

    lam: NDArray[np.float64]
    lower: float
    run: SubgradientRun
    theta: float
    #: ``L`` at ``lam``, the last step's bound
    bound: float = math.inf
    stall: int = 0
    since_gain: int = 0
    #: the longest step so far, s
    step_s: float = 0.0


def run_subgradient(
    best_path: PathFn,
    w: NDArray[np.float64],
    tgt: NDArray[np.int64],
    num_targets: int,
    lam0: ArrayLike,
    *,
    rule: StepRule = MILP_RULE,
    iterations: int = 200,
    timer: Timer | None = None,
    lower: float = -math.inf,
    plan0: NDArray[np.int64] | None = None,
    plan_value0: float = -math.inf,
    fill: Instance | None = None,
    record: bool = False,
    deadline: float | None = None,
) -> SubgradientRun:
    """Projected subgradient on ``L(lam)`` with Polyak steps and repair.

    Each step takes the longest path for weights ``w - lam[tgt]``, keeps
    each target's best collect of it (a feasible plan, by transitivity)
    and moves ``lam`` along ``g_t = 1 - (times t is on the path)``.

    Parameters
    ----------
    best_path
        The relaxation: longest path ``weights -> (value, collects)``.
    w, tgt, num_targets
        ``(m,)`` collect weights and targets (``0..num_targets-1``).
    lam0, rule
        ``(num_targets,)`` starting multipliers; step and stop tests.
    iterations, timer
        Stop after this many steps, or when the timer expires.
    lower
        Value of a known plan: Polyak's target (raised by each plan found).
    plan0, plan_value0
        The plan to improve on and its value.
    fill
        The instance, when ``w`` covers all its collects: a repaired path
        within :data:`FILL_WITHIN` of the best plan is then completed by
        :func:`~tasking_opt.solvers.heuristics.local_search.fill_gaps`.
    record
        Keep the per-step ``lower`` and ``upper`` lists.
    deadline
        The whole run's :func:`time.monotonic` deadline (None: none), past
        which the gap filling stops: ``timer`` may be a share of the
        limit, which a step's fill (seconds on big days) may pass.

    Returns
    -------
    SubgradientRun

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> inst = chain_instance(3)
    >>> pv = PathValues(inst)
    >>> tgt = inst.collects.target.astype(np.int64)
    >>> r = run_subgradient(pv.best_path, np.ones(3), tgt, inst.num_targets,
    ...                     np.zeros(inst.num_targets))
    >>> r.bound, r.plan.tolist(), r.stopped
    (3.0, [0, 1, 2], 'gap')
    """
    timer = timer or Timer()
    plan = np.asarray([] if plan0 is None else plan0, dtype=np.int64)
    lam = np.array(lam0, dtype=float)
    st = _State(lam, lower, SubgradientRun(lam.copy(), math.inf, plan,
                                           plan_value0), rule.theta)
    run = st.run
    stall_stop = STALL_STOP * rule.patience
    while run.iterations < iterations:
        run.stopped = _stop_before(st, rule, timer, stall_stop) or ""
        if run.stopped:
            return run
        t_step = timer.elapsed
        path = _step_path(st, rule, best_path, w, tgt)
        _keep_plan(st, path, w, tgt, fill, deadline)
        st.step_s = max(st.step_s, timer.elapsed - t_step)
        if record:
            run.lower.append(run.plan_value)
            run.upper.append(run.bound)
        run.stopped = (_stop_after(st, rule, timer, stall_stop)
                       or _move(st, rule, path, tgt, num_targets) or "")
        if run.stopped:
            return run
    run.stopped = "iterations"
    return run


def _stop_before(st: _State, rule: StepRule, timer: Timer,
                 stall_stop: int) -> str | None:
    """Begin a step (counted), unless it stops first and why."""
    st.run.iterations += 1
    if rule.stall_first and st.since_gain >= stall_stop:
        return "converged"
    if rule.time_first and (timer.expired()
                            or timer.remaining < st.step_s):
        st.run.iterations -= 1  # the step never began
        return "time_limit"
    return None


def _step_path(st: _State, rule: StepRule, best_path: PathFn,
               w: NDArray[np.float64],
               tgt: NDArray[np.int64]) -> NDArray[np.int64]:
    """One longest path at ``st.lam``; keeps the best bound, halves theta
    after ``patience`` steps without one."""
    run = st.run
    val, path = best_path(w - st.lam[tgt])
    run.solves += 1
    bound = st.bound = val + float(st.lam.sum())
    if rule.gained(bound, run.bound):
        run.bound, run.lam = bound, st.lam.copy()
        st.stall = st.since_gain = 0
    else:
        st.stall += 1
        st.since_gain += 1
        if st.stall >= rule.patience:
            st.theta, st.stall = st.theta * 0.5, 0
    return np.asarray(path, dtype=np.int64)


def _keep_plan(st: _State, path: NDArray[np.int64], w: NDArray[np.float64],
               tgt: NDArray[np.int64], fill: Instance | None,
               deadline: float | None = None) -> None:
    """Repair the path into a plan (gap-filled when near the best, until
    ``deadline``) and keep the better plan; the plan's value raises
    Polyak's target."""
    run = st.run
    rep = repair(path, tgt, w)
    rv = float(w[rep].sum())
    if fill is not None and rv > run.plan_value - FILL_WITHIN * abs(
            run.plan_value):
        rep = fill_gaps(fill, rep, w, deadline)
        rv = float(w[rep].sum())
    if rv > run.plan_value:
        run.plan, run.plan_value = rep, rv
    st.lower = max(st.lower, rv)


def _stop_after(st: _State, rule: StepRule, timer: Timer,
                stall_stop: int) -> str | None:
    """Why the loop stops after this step's plan, if it does."""
    if rule.closed(st.run.bound, st.lower):
        return "gap"
    if not rule.stall_first and st.since_gain >= stall_stop:
        return "converged"
    if not rule.time_first and timer.expired():
        return "time_limit"
    return None


def _move(st: _State, rule: StepRule, path: NDArray[np.int64],
          tgt: NDArray[np.int64], num_targets: int) -> str | None:
    """The projected Polyak step from the last bound; why not, if none."""
    g = 1.0 - np.bincount(tgt[path], minlength=num_targets)
    g[(st.lam <= 0) & (g > 0)] = 0.0  # lam = 0 cannot go lower
    norm = float(g @ g)
    if norm == 0:
        # the path is feasible and the multipliers complementary
        return "stationary"
    if st.theta < rule.min_theta:
        return "theta"
    st.lam = np.maximum(0.0, st.lam - st.theta * (st.bound - st.lower)
                        / norm * g)
    return None


@dataclass
class Multipliers:
    """Best multipliers found, their bound and the best repaired plan."""

    lam: NDArray[np.float64]
    bound: float
    plan: NDArray[np.int64]
    plan_value: float
    iterations: int
    #: of ``iterations``, the steps on the ng relaxation
    ng_iterations: int = 0
    #: what found ``bound``: ``"lagrangian"`` (subgradient steps) or
    #: ``"column generation"``
    source: str = "lagrangian"


def subgradient(
    pv: PathValues,
    w: NDArray[np.float64],
    tgt: NDArray[np.int64],
    num_targets: int,
    lower: float,
    *,
    iterations: int = 200,
    time_limit: float = math.inf,
    lam0: NDArray[np.float64] | None = None,
    theta: float = 1.0,
    patience: int = 10,
    instance: Instance | None = None,
    deadline: float | None = None,
) -> Multipliers:
    """Projected subgradient on ``L(lam)`` with Polyak steps
    (:func:`run_subgradient` with :data:`MILP_RULE`).

    Parameters
    ----------
    pv
        Path values over the collects of ``w`` (or any relaxation with a
        ``best_path`` method, e.g. :class:`~.ngchains.NgChains`).
    w
        ``(m,)`` weights of the collects of ``pv``.
    tgt
        ``(m,)`` target of each, in ``0..num_targets-1``.
    num_targets
        Number of targets.
    lower
        Value of a known plan: Polyak's target, and where to stop.
    iterations, time_limit
        Stop after this many longest paths or seconds.
    lam0
        Start (default: every target's best weight, whose bound is the
        trivial one, so that every later iterate can only improve on it).
    theta, patience
        Polyak factor, halved after ``patience`` steps without a better
        bound.
    instance
        The instance, when ``pv`` covers all its collects: a repaired path
        within :data:`FILL_WITHIN` of the best plan is then completed by
        :func:`~tasking_opt.solvers.heuristics.local_search.fill_gaps`,
        which lifts the plans well above the repaired paths.
    deadline
        The caller's :func:`time.monotonic` deadline, past which the gap
        filling stops (``time_limit`` is this stage's share).

    Returns
    -------
    Multipliers
        The multipliers with the smallest ``L`` seen.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> inst = chain_instance(3)
    >>> tgt = inst.collects.target.astype(np.int64)
    >>> m = subgradient(PathValues(inst), np.ones(3), tgt,
    ...                 inst.num_targets, 0.0)
    >>> m.bound, m.plan.tolist(), m.iterations
    (3.0, [0, 1, 2], 2)
    """
    if instance is not None and pv.m != instance.num_collects:
        raise ValueError(
            f"subgradient: gap filling needs whole-day path values "
            f"({instance.num_collects} collects), got {pv.m}")
    if lam0 is None:
        lam0 = target_best(tgt, w, num_targets)
    run = run_subgradient(
        pv.best_path, w, tgt, num_targets, lam0,
        rule=replace(MILP_RULE, theta=theta, patience=patience),
        iterations=iterations, timer=Timer(time_limit), lower=lower,
        fill=instance, deadline=deadline,
    )
    return Multipliers(run.lam, run.bound, run.plan, run.plan_value,
                       run.iterations)


def lagrangian_bound(
    instance: Instance,
    weight: NDArray[np.float64],
    *,
    lower: float = 0.0,
    iterations: int = 50,
    time_limit: float = math.inf,
    lam0: NDArray[np.float64] | None = None,
    theta: float = 0.25,
    patience: int = 5,
    fill: bool = True,
    ng: bool = False,
    deadline: float | None = None,
) -> Multipliers:
    """Subgradient minimisation of ``L(lam)`` over a whole day.

    Parameters
    ----------
    instance
        The instance.
    weight
        ``(n,)`` objective weight of each collect (reward or reward x p).
    lower
        Value of a known feasible plan (Polyak's target).
    iterations, time_limit
        Stop after this many steps or seconds.
    lam0
        Starting multipliers per target (default 0: on a busy day the
        binding limit is time, not targets, and ``L(0)`` is already far
        below the trivial bound).
    theta, patience
        Initial Polyak factor, halved after ``patience`` steps without a
        better bound.
    fill
        Complete near-best repaired paths with ``fill_gaps`` (see
        :func:`subgradient`); off where the budget is a few seconds and
        the steps are the bound.
    ng
        Once the no-return steps stop (converged) with time left, go on
        from their best multipliers on the ng relaxation
        (:func:`ng_subgradient`) until ``time_limit``.
    deadline
        The caller's :func:`time.monotonic` deadline, past which the gap
        filling stops.

    Returns
    -------
    Multipliers
        ``bound``: the smallest ``L(lam)`` seen, never above the trivial
        bound (every target at its best collect).

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> inst = chain_instance(3)
    >>> m = lagrangian_bound(inst, np.ones(3))
    >>> m.bound, m.plan.tolist(), m.iterations
    (3.0, [0, 1, 2], 1)
    """
    timer = Timer(time_limit)
    tgt = instance.collects.target.astype(np.int64)
    nt = instance.num_targets
    pv = PathValues(instance)
    lam = np.zeros(nt) if lam0 is None else np.asarray(lam0, dtype=float)
    mult = subgradient(
        pv, weight, tgt, nt, lower, iterations=iterations,
        time_limit=timer.remaining, lam0=lam, theta=theta, patience=patience,
        instance=instance if fill else None, deadline=deadline,
    )
    if ng and timer.remaining > 0:
        more = ng_subgradient(instance, pv, weight, mult.lam,
                              max(lower, mult.plan_value), timer.remaining,
                              fill, deadline)
        mult = merged(mult, more)
    wmax = target_best(tgt, weight, nt)
    if float(wmax.sum()) < mult.bound:
        # lam = max weight gives the trivial bound (the empty best path)
        mult.bound, mult.lam = float(wmax.sum()), wmax
    return mult


def ng_subgradient(
    instance: Instance, pv: PathValues, w: NDArray[np.float64],
    lam0: NDArray[np.float64], lower: float, time_limit: float,
    fill: bool = True, deadline: float | None = None,
) -> Multipliers:
    """Subgradient steps on the ng relaxation (chains that remember the
    open windows they visited, :class:`~tasking_opt.solvers.paths.ngchains.
    NgChains`) from ``lam0``, the converged no-return multipliers.

    Small steps (``theta = 0.1``): the no-return multipliers are already
    close. Each step costs several no-return passes, so this pays where
    time is left after the no-return steps converged.

    Parameters
    ----------
    instance, pv
        The instance and its whole-day path values (their chain structure
        is reused).
    w
        ``(n,)`` collect weights.
    lam0
        Starting multipliers per target.
    lower
        Value of a known plan (Polyak's target).
    time_limit
        Seconds.
    fill
        Gap-fill near-best repaired paths (:func:`subgradient`).
    deadline
        The caller's :func:`time.monotonic` deadline, past which the gap
        filling stops.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> inst = chain_instance(3)
    >>> pv = PathValues(inst)
    >>> m = ng_subgradient(inst, pv, np.ones(3), np.zeros(3), 0.0, 5.0)
    >>> m.bound, m.plan.tolist(), m.ng_iterations
    (3.0, [0, 1, 2], 1)
    """
    tgt = instance.collects.target.astype(np.int64)
    out = subgradient(
        NgChains.of_instance(instance, pv.chains), w, tgt,
        instance.num_targets, lower, iterations=1_000_000,
        time_limit=time_limit, lam0=lam0, theta=0.1, patience=10,
        instance=instance if fill else None, deadline=deadline,
    )
    out.ng_iterations = out.iterations
    return out


def merged(a: Multipliers, b: Multipliers) -> Multipliers:
    """The better bound (with its multipliers) and the better plan of two
    subgradient runs; iterations add up.

    Examples
    --------
    >>> a = Multipliers(np.zeros(1), 5.0, np.array([0]), 3.0, 10)
    >>> b = Multipliers(np.ones(1), 4.0, np.array([1]), 2.0, 7, 7)
    >>> m = merged(a, b)
    >>> m.bound, m.plan_value, m.iterations, m.ng_iterations
    (4.0, 3.0, 17, 7)
    """
    best = a if a.bound <= b.bound else b
    plan = a if a.plan_value >= b.plan_value else b
    return Multipliers(best.lam, best.bound, plan.plan, plan.plan_value,
                       a.iterations + b.iterations,
                       a.ng_iterations + b.ng_iterations, best.source)
