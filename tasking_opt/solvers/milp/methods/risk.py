"""The risk objectives by conflict component: a Lagrangian on the totals.

``cvar`` and ``mean-risk`` couple the targets only through the scenario
totals ``V_k``. CVaR at level ``alpha`` over ``K`` equally likely
scenarios (the scorer's definition, fractional boundary scenario
included) is the least weighted mean over the weights
``0 <= pi_k <= 1 / (alpha K)``, ``sum_k pi_k = 1``. Fixing such a ``pi``
relaxes the coupling: for every plan ``CVaR(x) <= sum_k pi_k V_k(x)``, so

    max_x sum_k pi_k V_k(x) >= the CVaR optimum

for every ``pi``, and the left side is a weighted scenario mean with
backups: a sum over targets, split exactly by the conflict components
(:func:`~.robust.solve_robust_components`). The weights here are those
of a multiset ``H`` of scenarios, the union of sets of at least
``ceil(alpha K)`` distinct scenarios each: ``pi_k = h_k / |H|`` (so
``pi_k <= 1 / (alpha K)``), and the weighted mean is the scenario mean
of the day whose planning scenarios are the columns of ``H``.
``mean-risk`` (mean + ``rho`` CVaR) takes the weights
``(1 - s) / K + s pi`` that ``1/K + rho pi`` becomes with whole
repeats: every scenario once and ``H`` ``m`` more times, for any whole
``0 <= m <= rho K / |H|`` (then ``s <= 1``), times ``1 + rho``
(:func:`risk_day`).

Each round (:func:`solve_risk_components`) adds to ``H`` the worst
scenarios of the best plan so far (where its CVaR's weights sit: the
averaged supergradient steps of the dual), solves that day one capture
MILP per component from the best plan, and keeps the better plan by the
full objective and the least bound. Rounds stop when the worst
scenarios repeat. The time left after them goes to the whole-day
capture MILP from the best plan (:func:`~.robust.solve_robust`), whose
bound closes the small days the relaxation leaves open (its duality gap:
the best plan for one set of weights need not be the best for the
CVaR).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from ....evaluate import is_feasible, realised_rewards
from ....instance import Instance
from ....plan import Plan
from ...base import SolutionStatus, Termination, Timer
from ..backends.highs import HighsOutcome
from ..options import MilpOptions
from .components import Split
from .robust import (
    capture_bound,
    robust_value,
    solve_robust,
    solve_robust_components,
)

__all__ = ["RISK_START_SHARE", "ROUND_SHARE", "DaySolver", "risk_day",
           "solve_risk_components", "worst_scenarios"]


#: Share of the limit for the expected-reward start where the risk
#: objectives run by scenario subsets, as for the whole-day capture MILP:
#: the rounds hedge the plan, the start is most of its value (on the
#: study's 1200-target 1000 m day, 60 s, one thread: 1060.3 with half of
#: the limit, 1067.2 with 70 %; at 5000 m 730.2 and 678.9, both far
#: above the whole-day MILP's 626.1).
RISK_START_SHARE = 0.7

#: Share of the time left that each round of the scenario subsets gets
#: (the rest goes on to the next round, then to the whole-day MILP).
ROUND_SHARE = 0.6
#: Rounds stop when less than this many seconds are left.
MIN_ROUND_S = 1.0


def worst_scenarios(rewards: NDArray[np.float64],
                    alpha: float) -> NDArray[np.int64]:
    """The ``ceil(alpha K)`` scenarios of least reward (ties: the first),
    sorted.

    Examples
    --------
    >>> worst_scenarios(np.array([5.0, 1.0, 3.0, 1.0]), 0.5).tolist()
    [1, 3]
    """
    k = rewards.shape[0]
    n = min(max(int(math.ceil(alpha * k - 1e-9)), 1), k)
    return np.sort(np.argsort(rewards, kind="stable")[:n]).astype(np.int64)


def risk_day(instance: Instance, opts: MilpOptions,
             history: NDArray[np.int64]) -> tuple[Instance, float]:
    """The day whose scenario mean, times the returned scale, is at least
    the risk objective of every plan (the module docstring's weights of
    the multiset ``history``).

    Parameters
    ----------
    instance
        The day with its K planning scenarios.
    opts
        Objective ``cvar`` or ``mean-risk`` (``risk_weight`` is ``rho``).
    history
        Scenario columns: the union of sets of at least ``ceil(alpha K)``
        distinct scenarios each (a column may repeat across sets).

    Returns
    -------
    day, scale
        ``instance`` with the weighted planning scenarios (no onboard
        resources: the capture MILPs do not plan them), and the factor on
        its scenario mean.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> day = chain_instance(3)
    >>> day.num_scenarios
    10
    >>> o = MilpOptions(objective="mean-risk", max_per_target=2)
    >>> sub, scale = risk_day(day, o, np.array([2, 7]))
    >>> sub.num_scenarios, scale
    (20, 2.0)
    >>> o = MilpOptions(objective="cvar", max_per_target=2)
    >>> risk_day(day, o, np.array([2, 7, 2, 5]))[0].num_scenarios
    4
    """
    feas = instance.feasible
    h = np.asarray(history, dtype=np.int64)
    if opts.objective == "cvar":
        return instance.replace(feasible=feas[:, h], onboard=None), 1.0
    rho = opts.risk_weight
    repeat = int(math.floor(rho * feas.shape[1] / h.shape[0] + 1e-9))
    cols = np.concatenate([np.arange(feas.shape[1]), np.tile(h, repeat)])
    return (instance.replace(feasible=feas[:, cols], onboard=None),
            1.0 + rho)


#: solves a round's day under its scenario mean from a plan:
#: ``(day, init, timer) -> (plan, outcome)``
DaySolver = Callable[[Instance, Plan, Timer], tuple[Plan, HighsOutcome]]


def solve_risk_components(
    instance: Instance, opts: MilpOptions, init: Plan | None, timer: Timer,
    split: Split, solve_day: DaySolver | None = None,
) -> tuple[Plan, HighsOutcome]:
    """``cvar`` or ``mean-risk`` by scenario subsets, one capture MILP per
    conflict component each round, then the whole-day capture MILP in
    the time left (the module docstring).

    Parameters
    ----------
    instance, opts
        The day and the options (a risk objective).
    init
        A feasible plan (the expected-reward start with its backups), or
        None (the empty plan).
    timer
        The solve's clock.
    split
        The day's conflict components.
    solve_day
        Solves a round's day under its scenario mean from the best plan
        (the solver's: its expected-reward start under the round's
        weights, then one capture MILP per component); default: the
        capture MILPs alone (:func:`~.robust.solve_robust_components`).

    Returns
    -------
    plan, outcome
        The best plan by the risk objective (never worth less than
        ``init``) and the run's termination, bound and details (``rounds``:
        each round's subset size, plan value and bound;
        ``bound_source``: ``"scenario subsets"`` where a round's bound is
        the least).
    """
    if init is None:
        init = Plan([], max_collects_per_target=opts.max_per_target)
    best, best_v = init, robust_value(instance, init, opts)
    bound, source = capture_bound(instance, opts), "captures"
    sub_opts = replace(opts, objective=("scenario" if opts.max_per_target > 1
                                        else "expected"))
    rounds: list[dict[str, float | int | str]] = []
    tried: set[bytes] = set()
    history = np.zeros(0, dtype=np.int64)
    while timer.remaining > MIN_ROUND_S:
        subset = worst_scenarios(
            realised_rewards(_allowing(best, opts), instance), opts.cvar_alpha)
        if subset.tobytes() in tried:
            break
        tried.add(subset.tobytes())
        history = np.concatenate([history, subset])
        day, scale = risk_day(instance, opts, history)
        clock = (timer.held_back((1.0 - ROUND_SHARE) * timer.remaining)
                 if math.isfinite(timer.remaining) else timer)
        if solve_day is None:
            plan, out = solve_robust_components(day, sub_opts, best, clock,
                                                split)
        else:
            plan, out = solve_day(day, best, clock)
        feasible = is_feasible(plan, instance)
        value = robust_value(instance, plan, opts) if feasible.ok else -math.inf
        rounds.append({"scenarios": int(history.shape[0]),
                       "value": round(value, 6) if feasible.ok
                       else f"infeasible ({feasible.reason}): not kept",
                       "bound": round(scale * out.bound, 6),
                       "termination": out.termination.value})
        if scale * out.bound < bound:
            bound, source = scale * out.bound, "scenario subsets"
        if value > best_v + 1e-9:
            best, best_v = plan, value
        if _meets(best_v, bound):
            break
    details: dict[str, object] = {"rounds": rounds}
    term = Termination.TIME_LIMIT if timer.expired() else Termination.UNKNOWN
    if not _meets(best_v, bound) and timer.remaining > 0:
        best, best_v, whole = _whole_day(instance, opts, best, best_v, timer)
        details["whole_day"] = {
            "termination": whole.termination.value,
            **{k: whole.details[k] for k in ("bound_source", "capture_model")
               if k in whole.details}}
        term = whole.termination
        if whole.bound is not None and whole.bound < bound:
            bound = whole.bound
            source = str(whole.details.get("bound_source", "highs"))
    details["bound_source"] = source
    if _meets(best_v, bound):
        term = Termination.OPTIMAL
    status = (SolutionStatus.OPTIMAL if term == Termination.OPTIMAL
              else SolutionStatus.FEASIBLE)
    return best, HighsOutcome(term, status, None, best_v, bound,
                              timer.elapsed, details)


def _whole_day(instance: Instance, opts: MilpOptions, best: Plan,
               best_v: float, timer: Timer
               ) -> tuple[Plan, float, HighsOutcome]:
    """The whole-day capture MILP from ``best`` in the time left: the
    better plan, its value and the MILP's outcome."""
    plan, whole = solve_robust(instance, opts, best, timer)
    if plan is not None and robust_value(instance, plan, opts) > best_v:
        best, best_v = plan, robust_value(instance, plan, opts)
    return best, best_v, whole


def _meets(value: float, bound: float) -> bool:
    """``value`` reaches ``bound`` (relative rounding tolerance)."""
    return value >= bound - 1e-9 * max(1.0, abs(bound))


def _allowing(plan: Plan, opts: MilpOptions) -> Plan:
    """``plan`` scored with the options' backups."""
    return Plan(plan.collects, max_collects_per_target=opts.max_per_target)
