"""The robust objectives: capture MILPs, by component or over the day.

With backup collects (``max_collects_per_target > 1``) a target's reward
counts once per scenario, and ``cvar`` and ``mean-risk`` couple every target
through the scenario totals: no weight per collect says what a plan is
worth, so the Lagrangian bound does not apply. The scenario mean (and
``expected`` with backups, the same objective) is still a sum over
targets, so it splits into the conflict components exactly
(:func:`solve_robust_components`: one capture MILP per component, the
bound the sum of theirs). The risk objectives are one model over the day
(:func:`solve_robust`; :mod:`..formulations.objective`, the capture model)
solved from the warm start, and the bound reported is the least of the
backend's and the everything-captured one.

The model's build and the engine's set-up (loading the model, HiGHS's
clique table, CP-SAT's translation) call no clock: each is started only
when its estimate fits in the time left, else the warm start is the
answer (``details["capture_model"]`` says which stage was left out).
"""

from __future__ import annotations

import math

import numpy as np

from ....evaluate import is_feasible, realised_rewards
from ....instance import Instance
from ....plan import Plan
from ...base import SolutionStatus, Termination, Timer
from ...heuristics.backups import objective_values
from ..backends.highs import (
    EXIT_S,
    FEASIBILITY_JUMP_S_PER_NONZERO,
    HighsOutcome,
)
from ..backends.select import solve_model
from ..formulations.build import build
from ..options import MilpOptions
from .components import (
    NONZEROS_PER_PAIR,
    CaptureValue,
    ComponentSettings,
    Split,
    solve_components,
)
from .direct import ROOT_S_PER_NONZERO

__all__ = [
    "CAPTURE_BUILD_S_PER_COLLECT", "SETUP_S_PER_NONZERO",
    "SPLIT_START_SHARES", "capture_bound", "robust_value", "solve_robust",
    "solve_robust_components", "split_start_share",
]

#: Seconds per collect the capture model's build takes (K = 100 linearised
#: scenarios, 2500 m: 1.8e-4 s on a 66,155-collect day, 0.9e-4 s on a
#: 33,126-collect one, on a loaded 2-core machine): with less time left
#: the warm start is the answer.
CAPTURE_BUILD_S_PER_COLLECT = 1.6e-4
#: Seconds per nonzero each engine spends before its first interrupt
#: check: HiGHS loads the model and sets up the MIP (3 s + 5.7 s for 17.4
#: million nonzeros with presolve off), CP-SAT's model is translated in
#: Python (8e-7 s per nonzero), cvxpy canonicalises it.
SETUP_S_PER_NONZERO = {"highs": 5e-7, "cpsat": 1e-6, "pyomo": 2e-6,
                       "cvxpy": 2e-6}
#: Least and most share of the limit for the expected-reward start where
#: the capture MILPs are one per component (:func:`split_start_share`).
#: Where the big components get no capture MILP the start is all the
#: scenario mean gets on them: on the study's 1200-target 1000 m day (60
#: s) a start cut at 90 % ended 0.01 below the expected-reward run of the
#: full minute, whose plan the start and its backups should only raise.
SPLIT_START_SHARES = (0.5, 0.97)
#: The component capture MILPs that fit get this many times their root's
#: estimated need (their proofs take longer than the root).
SPLIT_NEED_FACTOR = 3.0
#: The capture stage keeps at least this many times the seconds a HiGHS
#: run may take to hand back its answer.
SPLIT_EXIT_RESERVE = 3.0
#: Seconds per nonzero a component's capture MILP needs for its root (the
#: components method's rule for starting a component).
_ROOT_S = ROOT_S_PER_NONZERO + FEASIBILITY_JUMP_S_PER_NONZERO


def robust_value(instance: Instance, plan: Plan, opts: MilpOptions) -> float:
    """What ``plan`` is worth under the options' scenario objective (the
    shared scorer's definition)."""
    plan = Plan(plan.collects,
                max_collects_per_target=opts.max_per_target)
    return _value(realised_rewards(plan, instance), opts)


def capture_bound(instance: Instance, opts: MilpOptions) -> float:
    """The objective of the plan that captures every target in every
    scenario where any of its collects is feasible: no plan does better
    (every objective is monotone in the scenario rewards)."""
    any_feas = np.zeros((instance.num_targets, instance.num_scenarios), bool)
    np.logical_or.at(any_feas, instance.collects.target, instance.feasible)
    return _value(instance.targets.reward @ any_feas.astype(np.float64),
                  opts)


def _value(rewards: np.ndarray, opts: MilpOptions) -> float:
    """The options' objective of the scenario rewards ``rewards``."""
    return float(objective_values(rewards[None], opts.objective,
                                  opts.cvar_alpha, opts.risk_weight)[0])


def solve_robust(
    instance: Instance, opts: MilpOptions, init: Plan | None, timer: Timer,
) -> tuple[Plan | None, HighsOutcome]:
    """One capture MILP from the warm start ``init``.

    Returns
    -------
    plan, outcome
        The plan (never worth less than ``init``; None without a start and
        a backend plan) and the run's termination, bound and details.
    """
    frontend = (opts.frontend if opts.frontend != "highs"
                else "cpsat" if opts.engine == "cpsat" else "highs")
    if init is not None and timer.remaining < (
            CAPTURE_BUILD_S_PER_COLLECT * instance.num_collects):
        return _kept(instance, opts, init, timer,
                     "not built (its build does not fit in the time left)")
    b = build(instance, opts.formulation, opts.objective,
              max_per_target=opts.max_per_target, alpha=opts.cvar_alpha,
              risk_weight=opts.risk_weight)
    build_s = timer.elapsed
    nnz = int(b.model.matrix().nnz)
    if init is not None and timer.remaining < (
            SETUP_S_PER_NONZERO.get(frontend, 2e-6) * nnz):
        plan, out = _kept(instance, opts, init, timer,
                          f"built, not solved ({frontend}'s set-up of "
                          f"{nnz:,} nonzeros does not fit in the time left)")
        out.details["build_s"] = round(build_s, 3)
        return plan, out
    warm = b.warm_start(init) if init is not None else None
    out = solve_model(frontend, b.model, opts.highs,
                      max(timer.remaining, 0.01), warm)
    out.details.update({
        "build_s": round(build_s, 3), "engine": frontend,
        "capture_columns": int(b.scenario.group_target.shape[0])
        if b.scenario is not None and hasattr(b.scenario, "group_target")
        else 0,
        "model_rows": b.model.num_rows, "model_columns": b.model.num_cols,
    })
    plan = b.plan(out.values) if out.values is not None else None
    if plan is not None and not is_feasible(plan, instance).ok:
        out.details["backend_plan"] = "infeasible (warm start kept)"
        plan = None
    if init is not None and (
            plan is None or robust_value(instance, plan, opts)
            < robust_value(instance, init, opts) - 1e-9):
        if plan is not None:
            out.details["backend_plan"] = "worse than the warm start (kept)"
        plan = init
        if out.termination == Termination.OPTIMAL:
            out.termination = Termination.UNKNOWN
        out.status = SolutionStatus.FEASIBLE
    trivial = capture_bound(instance, opts)
    if out.bound is None or not math.isfinite(out.bound) or \
            out.bound > trivial:
        out.bound = trivial
        out.details["bound_source"] = "captures"
    else:
        out.details["bound_source"] = frontend
    if plan is not None:
        _value_against_bound(instance, plan, opts, out)
    return plan, out


def split_start_share(instance: Instance, split: Split,
                      time_limit: float) -> float:
    """Share of ``time_limit`` for the expected-reward start where the
    scenario mean with backups runs one capture MILP per component.

    A component whose capture MILP needs more than the most the capture
    stage may get (``1 - SPLIT_START_SHARES[0]`` of the limit) for
    :data:`SPLIT_NEED_FACTOR` x its root keeps its part of the start:
    more time for the start is all it can use. The capture stage keeps
    that much for the others and :data:`SPLIT_EXIT_RESERVE` x
    :data:`~..backends.highs.EXIT_S` (the components run only with more
    than twice that left), the start the rest, within
    :data:`SPLIT_START_SHARES`.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> from tasking_opt.solvers.milp.methods.components import (
    ...     target_components)
    >>> day = chain_instance(3)
    >>> round(split_start_share(day, target_components(day), 60.0), 3)
    0.95
    """
    low, high = SPLIT_START_SHARES
    if not math.isfinite(time_limit) or time_limit <= 0:
        return high
    collects = np.bincount(split.label[instance.collects.target],
                           minlength=split.count)
    need = SPLIT_NEED_FACTOR * _ROOT_S * (
        NONZEROS_PER_PAIR * split.pairs + collects)
    fits = need <= (1.0 - low) * time_limit
    share = 1.0 - (float(need[fits].sum())
                   + SPLIT_EXIT_RESERVE * EXIT_S) / time_limit
    return float(min(max(share, low), high))


def solve_robust_components(
    instance: Instance, opts: MilpOptions, init: Plan | None, timer: Timer,
    split: Split,
) -> tuple[Plan | None, HighsOutcome]:
    """The scenario mean with backups, one capture MILP per conflict
    component (:func:`~.components.solve_components`).

    Every component's MILP starts from its part of ``init`` (the
    expected-reward plan with its backups: the capture MILP improves a
    start, it is slow to find one); the time is shared as for
    ``expected``. The bound is the sum of the components' bounds, each at
    most its targets all captured wherever one of their collects is
    feasible.

    Returns
    -------
    plan, outcome
        The plan (never worth less than ``init``) and the run's
        termination, bound and details.
    """
    settings = ComponentSettings(
        opts.formulation, opts.objective, opts.highs, _ROOT_S,
        cold_first=False, engine=opts.engine,
        max_per_target=opts.max_per_target)
    co = solve_components(instance, split,
                          CaptureValue(instance, opts.max_per_target),
                          init, settings, timer)
    plan = co.plan
    out = HighsOutcome(co.termination, co.status, None, None,
                       min(co.bound, capture_bound(instance, opts)),
                       timer.elapsed, co.details)
    if init is not None and robust_value(instance, plan, opts) < \
            robust_value(instance, init, opts) - 1e-9:
        out.details["backend_plan"] = "worse than the warm start (kept)"
        plan = init
        if out.termination == Termination.OPTIMAL:
            out.termination = Termination.UNKNOWN
        out.status = SolutionStatus.FEASIBLE
    _value_against_bound(instance, plan, opts, out)
    return plan, out


def _kept(instance: Instance, opts: MilpOptions, init: Plan, timer: Timer,
          why: str) -> tuple[Plan, HighsOutcome]:
    """The warm start as the answer where the capture MILP cannot run in
    the time left: cut by the limit, bounded by the captures bound (or
    optimal where it meets it)."""
    out = HighsOutcome(Termination.TIME_LIMIT, SolutionStatus.FEASIBLE,
                       None, None, None, timer.elapsed,
                       {"capture_model": why})
    value = robust_value(instance, init, opts)
    bound = capture_bound(instance, opts)
    out.objective, out.bound = value, bound
    out.details["bound_source"] = "captures"
    if value >= bound - 1e-9 * max(1.0, abs(bound)):
        out.termination = Termination.OPTIMAL
        out.status = SolutionStatus.OPTIMAL
    return init, out


def _value_against_bound(instance: Instance, plan: Plan, opts: MilpOptions,
                         out: HighsOutcome) -> None:
    """Set ``out.objective`` to ``plan``'s robust value, and call the run
    optimal where that meets the bound (the plan kept, a warm start,
    may meet it without the MILP proving it)."""
    out.objective = robust_value(instance, plan, opts)
    if out.termination != Termination.OPTIMAL and \
            out.objective >= out.bound - 1e-9 * max(1.0, abs(out.bound)):
        out.termination = Termination.OPTIMAL
        out.status = SolutionStatus.OPTIMAL
