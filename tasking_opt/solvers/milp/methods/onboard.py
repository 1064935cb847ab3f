"""One MILP over the day with the onboard resources planned in it.

The storage and battery rows (:mod:`..formulations.resources`) couple a
satellite's whole day, so no decomposition of the collects (components,
rolling, LNS, Lagrangian fixing) is valid with them: the day is one model,
a fleet's satellites each with their own rows. The warm start is the usual
heuristic plan made flyable by
:func:`~tasking_opt.solvers.downlinks.schedule_downlinks`; the plan
returned carries its downlinks.

Where the model is exact
(:attr:`~..formulations.resources.ResourceRows.exact`: the slewing power
equals the idle power wherever power is modelled) its bound is the MILP's,
valid for the resource problem. Elsewhere two models run, each in half the
time left: the relaxed one (the load outside activities at the lesser of
idle and slewing power), whose MILP bound holds for the resource problem
and whose plan, where it keeps the true rules, is optimal when that model
is; then, unless that proved the plan, the conservative one (slewing
charged over each activity's longest slew), whose plans the scorer always
accepts. The plan is the best that keeps the rules (the warm start at the
least), the bound the relaxed model's (the trivial bound, every target at
its best collect, where it has none).
"""

from __future__ import annotations

import math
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
    trivial_bound,
)
from ...downlinks import schedule_downlinks
from ..backends.highs import HighsOutcome
from ..backends.select import solve_model
from ..formulations.build import Built, build
from ..formulations.resources import ResourceRows, plan_fits
from ..options import AUTO_DIRECT_MAX, MilpOptions

__all__ = ["AUTO_ONBOARD_MAX_ACTIVITIES", "THROUGHPUT_MAX_COLLECTS",
           "THROUGHPUT_SHARE", "flyable_start",
           "searched_plan", "solve_onboard", "throughput_bound",
           "unplanned_reason"]


#: ``method=auto`` plans onboard resources in the MILP up to this many
#: activities (collects and downlink slots) on any one satellite: the
#: battery's slewing windows take a row per activity and time segment with
#: every activity that may start in it, which grows with the square of the
#: activities' density (26 G nonzeros on the 66,155-collect day of
#: ``models/resources-1sat.toml``)
AUTO_ONBOARD_MAX_ACTIVITIES = 5_000


def unplanned_reason(opts: MilpOptions, method: str,
                     instance: Instance) -> str | None:
    """Why these options cannot plan the onboard resources in the MILP
    (``None``: they can): a decomposition (the storage and battery rows
    couple a satellite's whole day), CP-SAT (their columns are
    continuous), a capture model, or ``method=auto`` on a day above
    :data:`~..options.AUTO_DIRECT_MAX` collects or
    :data:`AUTO_ONBOARD_MAX_ACTIVITIES` activities on one satellite (one
    model over the day would not build or solve). There ``method=auto``
    takes :func:`throughput_bound` and :func:`searched_plan`; the other
    options plan the collects as without resources and ``make_result``
    flies the plan
    (:func:`~tasking_opt.solvers.downlinks.schedule_downlinks`).

    ``method`` is the method as asked.
    """
    num_collects = instance.num_collects
    if method not in ("auto", "direct"):
        return (f"method {method!r} decomposes the day, which the storage "
                "and battery rows couple")
    if opts.frontend == "cpsat" or opts.engine == "cpsat":
        return "CP-SAT takes no continuous storage and charge columns"
    if opts.robust:
        return ("backups and risk objectives plan no onboard resources in "
                "the MILP")
    if method == "auto" and num_collects > AUTO_DIRECT_MAX:
        return (f"{num_collects:,} collects: above {AUTO_DIRECT_MAX:,}, "
                "method auto plans the collects without the resource rows")
    if method == "auto":
        ob = instance.onboard
        assert ob is not None
        s_num = instance.num_satellites
        per = (np.bincount(instance.collect_satellite, minlength=s_num)
               + np.bincount(ob.downlinks.satellite, minlength=s_num))
        if per.max() > AUTO_ONBOARD_MAX_ACTIVITIES:
            return (f"{int(per.max()):,} activities on one satellite: above "
                    f"{AUTO_ONBOARD_MAX_ACTIVITIES:,}, method auto plans the "
                    "collects without the resource rows (method=direct "
                    "builds them)")
    return None


#: Share of the time limit the throughput bound takes where the MILP
#: plans the collects without the resource rows (:func:`throughput_bound`)
THROUGHPUT_SHARE = 0.35
#: ... on days of at most this many collects: on the 736,373-collect day
#: of ``models/resources-fleet.toml`` its model takes 50 s to build and
#: HiGHS gives no bound in 100 s more (66,155 collects: 2 s and 40 s)
THROUGHPUT_MAX_COLLECTS = 200_000


def throughput_bound(instance: Instance, opts: MilpOptions,
                     time_limit: float) -> tuple[float | None, dict]:
    """A bound of the resource problem from the storage and downlinks
    alone: the MILP over the collects with one collect per target, the
    downlinks with their conflicts (between slots and with collects) and
    the exact storage balance (:class:`~..formulations.resources.
    ResourceRows`), without the agility rows between collects and
    without the battery. Every plan of the resource problem is a plan of
    this one, so its MILP bound holds; where storage and downlinks limit
    the day (a store that holds a quarter of the day's imaging) it lies
    close to the optimum, far below the collect-only bound.

    Returns the bound (None where the run gave none) and what to report
    in ``details``.
    """
    from ...paths.restricted import local_structure
    from ..formulations.model import LinearModel
    from ..formulations.objective import set_objective
    from ..formulations.pairwise import add_target_rows

    ls = local_structure(instance, None, opts.max_per_target)
    model = LinearModel()
    x = model.add_columns("x", ls.size, 0.0, 1.0, integer=True)
    add_target_rows(model, ls, x)
    set_objective(model, instance, ls, opts.objective, opts.cvar_alpha,
                  opts.risk_weight)
    ResourceRows(instance, ls, relaxed=True, battery=False).build(model, x)
    highs = replace(opts.highs, presolve="noprobe")
    out = solve_model("highs", model, highs, max(time_limit, 0.01))
    bound = out.bound if out.bound is not None and math.isfinite(
        out.bound) else None
    return bound, {"termination": out.termination.value,
                   "bound": None if bound is None else round(bound, 6),
                   "objective": None if out.objective is None
                   else round(float(out.objective), 6)}


def searched_plan(instance: Instance, time_limit: float) -> Plan:
    """The plan of the resource-aware forward search (the ``mdp``
    solver's, :mod:`tasking_opt.solvers.mdp.resource_search`, its
    defaults: depth 3, look-ahead 120 s, downlink value ``price``) paced
    within ``time_limit``: collects and downlinks that keep every rule.
    The MILP takes it as its plan on days whose resource rows are too
    big for one model, where a plan of collects made flyable loses
    what the storage cannot hold."""
    from ...heuristics.fleet_order import chain_ordered
    from ...mdp.resource_search import ResourceForward
    from ...mdp.resources import ResourceModel

    rm = ResourceModel(instance, 120.0)
    root = ResourceForward(rm, 3, 0.95, False, 0).plan(
        Timer(max(time_limit, 0.01)), True)
    return Plan(chain_ordered(instance, root.collects()),
                downlinks=root.downlinks())


def flyable_start(instance: Instance, plan: Plan) -> Plan:
    """``plan`` where its collects and downlinks already keep the onboard
    rules, else its collects made flyable by ``schedule_downlinks``."""
    if plan.downlinks.size and plan_fits(instance, plan) and \
            is_feasible(plan, instance).ok:
        return plan
    return schedule_downlinks(instance, plan)


def solve_onboard(
    instance: Instance, opts: MilpOptions, init: Plan | None, timer: Timer,
) -> tuple[Plan | None, HighsOutcome]:
    """One MILP over the day with the resource rows (module docstring).

    Parameters
    ----------
    instance, opts
        An instance with onboard resources and the options.
    init
        A flyable warm-start plan (:func:`flyable_start`) or None.
    timer
        The solve's clock.

    Returns
    -------
    plan, outcome
        The plan with its downlinks (None where the MILP found none and
        there was no start), and the run's termination, bound and details.
    """
    w = collect_weights(instance, opts.objective)
    b = build(instance, opts.formulation, opts.objective, onboard=True)
    rows = b.resources
    exact = rows is None or rows.exact
    details: dict = {"build_s": round(timer.elapsed, 3),
                     "engine": opts.frontend}
    bound_out: HighsOutcome | None = None
    best = init
    if not exact:
        rb = build(instance, opts.formulation, opts.objective, onboard=True,
                   relaxed=True)
        bound_out, got = _run(instance, rb, opts, init,
                              0.5 * timer.remaining)
        details["relaxed"] = {"termination": bound_out.termination.value,
                              "plan_keeps_the_rules": got is not None}
        best = _better(w, got, best)
        if got is not None and best is got and \
                bound_out.termination == Termination.OPTIMAL:
            # the relaxation's optimum keeps the true rules: optimal
            bound_out.details.update(details)
            _describe(bound_out, rows, exact, "relaxed model")
            bound_out.objective = float(w[got.collects].sum())
            if bound_out.bound is not None:
                bound_out.bound = min(float(bound_out.bound),
                                      trivial_bound(instance, opts.objective))
            return got, bound_out
    out, got = _run(instance, b, opts, best, timer.remaining)
    out.details.update(details)
    plan = _better(w, got, best)
    if got is None and out.values is not None:
        out.details["backend_plan"] = "breaks a resource rule once " \
            "rounded (warm start kept)"
    if plan is not got:
        if out.termination == Termination.OPTIMAL:
            out.termination = Termination.UNKNOWN
        out.status = (SolutionStatus.NONE if plan is None
                      else SolutionStatus.FEASIBLE)
    if plan is not None:
        out.objective = float(w[plan.collects].sum())
    trivial = trivial_bound(instance, opts.objective)
    src = out if exact else bound_out
    if src is not None and src.bound is not None and \
            math.isfinite(src.bound):
        out.bound = min(float(src.bound), trivial)
        _describe(out, rows, exact,
                  "highs" if exact else "highs (relaxed model)")
    else:
        out.bound = trivial
        _describe(out, rows, exact, "targets")
    if not exact and out.termination == Termination.OPTIMAL:
        # the conservative model's optimum, not the resource problem's
        out.termination = Termination.GAP
        out.status = SolutionStatus.FEASIBLE
    return plan, out


def _run(instance: Instance, b: Built, opts: MilpOptions, init: Plan | None,
         time_limit: float) -> tuple[HighsOutcome, Plan | None]:
    """Solve ``b`` from ``init``: the outcome and its plan where that
    keeps the true rules (None where it does not or there is none)."""
    warm = b.warm_start(init) if init is not None else None
    out = solve_model(opts.frontend, b.model, opts.highs,
                      max(time_limit, 0.01), warm)
    if out.termination == Termination.INFEASIBLE:
        raise SolverError("MILP with onboard resources reported infeasible "
                          "(model bug: the empty plan is feasible)")
    plan = b.plan(out.values) if out.values is not None else None
    if plan is not None and not (plan_fits(instance, plan)
                                 and is_feasible(plan, instance).ok):
        plan = None
    return out, plan


def _better(w: NDArray[np.float64], plan: Plan | None,
            than: Plan | None) -> Plan | None:
    """``plan`` unless ``than`` is worth more (or ``plan`` is None)."""
    if plan is None:
        return than
    if than is not None and float(w[plan.collects].sum()) < float(
            w[than.collects].sum()) - 1e-9:
        return than
    return plan


def _describe(out: HighsOutcome, rows: ResourceRows | None, exact: bool,
              source: str) -> None:
    out.details["bound_source"] = source
    out.details["resources"] = {
        "downlink_columns": 0 if rows is None else rows.num_downlinks,
        "activity_conflict_rows": 0 if rows is None
        else rows.num_conflict_rows,
        "slewing_load": "exact" if exact else "conservative"}
