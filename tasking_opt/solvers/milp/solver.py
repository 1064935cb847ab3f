"""The ``milp`` solver classes: the option table, the method, the Result.

:class:`MilpSolver` turns the checked options into a
:class:`~.options.MilpOptions`, finds the warm start, hands the day to one
method (:mod:`.methods.direct`, :mod:`.methods.fixing` or
:mod:`.methods.lns`) and builds the :class:`~..base.Result`.
"""

from __future__ import annotations

import importlib.util
import math
import time
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any, ClassVar

from ...instance import Instance
from ...plan import Plan
from ..base import (
    BACKUP_OPTIONS,
    OBJECTIVES,
    RISK_OPTIONS,
    Option,
    Result,
    SolutionStatus,
    SolveParams,
    SolverBase,
    Termination,
    Timer,
    collect_weights,
    make_result,
    register,
    trivial_bound,
)
from ..heuristics.backups import insert_backups
from ..heuristics.warm_start import heuristic_plan
from ..paths.chains import repair
from .backends.cpsat import cpsat_available, cpsat_version
from .backends.highs import (
    PRESOLVE_MAX_NONZEROS,
    PRESOLVE_MAX_NONZEROS_PER_COLUMN,
    HighsOutcome,
    highs_version,
    write_model,
)
from .backends.select import CPSAT_MAX_COLLECTS, CPSAT_MIN_DENSITY
from .formulations.build import FORMULATIONS, build
from .formulations.conflicts import OutOfTime, candidate_pairs
from .formulations.resources import models_resources
from .methods.components import Split, target_components
from .methods.direct import (
    SPLIT_POLISH_SHARE,
    one_model_engine,
    polish_focus,
    real_split,
    solve_direct,
)
from .methods.fixing import solve_lagrangian_fixing
from .methods.lns import solve_decomposed
from .methods.onboard import (
    THROUGHPUT_MAX_COLLECTS,
    THROUGHPUT_SHARE,
    flyable_start,
    searched_plan,
    solve_onboard,
    throughput_bound,
    unplanned_reason,
)
from .methods.risk import (
    RISK_START_SHARE,
    DaySolver,
    solve_risk_components,
)
from .methods.robust import (
    CAPTURE_BUILD_S_PER_COLLECT,
    robust_value,
    solve_robust,
    solve_robust_components,
    split_start_share,
)
from .options import (
    AUTO_DIRECT_MAX,
    DIRECT_MAX_COLLECTS,
    ENGINES,
    FIX_AUTO_MAX,
    FIX_MAX_COLLECTS,
    FRONTENDS,
    LNS_COLLECTS,
    LNS_FLOW_SUB_S,
    LNS_SUB_S,
    METHODS,
    MilpOptions,
    auto_method,
)

__all__ = [
    "DIRECT_MAX_COLLECTS", "CpsatSolver", "MilpCvxpySolver",
    "MilpFixingSolver", "MilpSolver", "engines_used",
]

#: Share of the time limit the warm start's polish may take: for one MILP
#: (HiGHS's root seldom improves a good start), and for the decompositions
#: (whose bound and passes need the time).
POLISH_SHARE_DIRECT = 0.25
POLISH_SHARE_DECOMPOSED = 0.1
#: ... and for CP-SAT, whose own search workers (feasibility jump, LNS)
#: find good plans within seconds: the warm start is the floor and a hint.
POLISH_SHARE_CPSAT = 0.05
#: Share of the limit a robust objective may spend on its warm start, the
#: expected-reward plan found by the usual method (small days prove it in
#: a fraction of that and leave the rest to the capture MILP; on the
#: 1200-target 1000 m day with K = 100, 40 % of 120 s left a start the
#: capture MILP could not improve: 1051.0, where the expected plan of the
#: full 120 s is worth 1071.2).
ROBUST_FIRST_SHARE = 0.7
#: Where the rest of the limit cannot pay for the capture model's build
#: (so the capture MILP is not started), the expected-reward start takes
#: this share of the limit instead, and the backup insertion the rest.
ROBUST_ALONE_SHARE = 0.8
#: Seconds per collect that the conflict components (every conflicting
#: pair) and the paper's graph (its label matrices) take at the least;
#: neither calls a clock, so with less time left they are left out.
SPLIT_S_PER_COLLECT = 3e-5
#: ... and the components take this many seconds per candidate pair that
#: their conflict test reads (CPU time: 3.6 s for the 28.8 million of a
#: 66,155-collect K = 100 day, 0.6 s for the 7.3 million of a 33,126-one).
SPLIT_S_PER_CANDIDATE_PAIR = 1.3e-7
#: Seconds per collect the warm start's greedy floor takes (two greedy
#: plans, 2.8 s for 66,155 collects on a loaded machine): the components
#: stop in time to leave it.
FLOOR_S_PER_COLLECT = 2e-5
PAPER_GRAPH_S_PER_COLLECT = 4e-5


def _one_cpsat_model(instance: Instance, opts: MilpOptions,
                     split: Split | None) -> bool:
    """Whether CP-SAT solves the day as one model (its own workers find
    good plans fast: the warm start's polish is short)."""
    if opts.frontend == "cpsat":
        return True
    if opts.method != "direct" or split is None or split.count != 1:
        return False
    return one_model_engine(opts, instance.num_collects,
                            int(split.pairs.sum())) == "cpsat"


def _warm_start(instance: Instance, opts: MilpOptions,
                split: Split | None, cold: bool, timer: Timer) -> Plan:
    """The heuristic warm start: greedy, the paper's graph and the
    repaired longest chain, polished by iterated ejection search.

    Where the day splits for real (``cold``), HiGHS starts each component
    cold, so the polish is short, works on the components too big for a
    MILP in the limit only, and the paper's graph is left out; it is left
    out too where the time left cannot pay for its label matrices. The
    polish never gets more than the time left.
    """
    share = (POLISH_SHARE_CPSAT if _one_cpsat_model(instance, opts, split)
             else POLISH_SHARE_DIRECT if opts.method == "direct"
             else POLISH_SHARE_DECOMPOSED)
    focus = None
    if cold:
        assert split is not None
        share = SPLIT_POLISH_SHARE
        focus = polish_focus(instance, split, opts.time_limit)
    paper = not cold and (
        timer.remaining >= PAPER_GRAPH_S_PER_COLLECT * instance.num_collects)
    return heuristic_plan(
        instance, opts.objective,
        polish_time=max(min(share * opts.time_limit, timer.remaining), 0.0),
        kicks=opts.polish_kicks, seed=opts.highs.seed,
        paper_graph=paper, focus=focus, timer=timer)


def _split(instance: Instance, opts: MilpOptions,
           timer: Timer) -> Split | None:
    """The conflict components where ``direct`` solves them one by one
    (None: one model), unless the time left cannot pay for them or runs
    out while they are found."""
    if not (opts.method == "direct" and opts.frontend in ("highs", "cpsat")
            and opts.components):
        return None
    if timer.remaining < SPLIT_S_PER_COLLECT * instance.num_collects:
        return None
    if timer.remaining < SPLIT_S_PER_CANDIDATE_PAIR * candidate_pairs(
            instance):
        return None
    try:
        # its conflict test reads the clock between chunks: a machine
        # slower than the estimate loses a chunk, not the limit
        return target_components(
            instance, deadline=time.monotonic() + timer.remaining
            - FLOOR_S_PER_COLLECT * instance.num_collects)
    except OutOfTime:
        return None


def _not_below_start(
    instance: Instance, opts: MilpOptions, plan: Plan, init: Plan | None,
    term: Termination, status: SolutionStatus, details: dict[str, Any],
) -> tuple[Plan, Termination, SolutionStatus]:
    """The method's plan, or the warm start where that is worth more (a
    backend cut by its limit or inaccurate can return less)."""
    if init is None:
        return plan, term, status
    if _value(instance, opts, plan) >= _value(instance, opts, init) - 1e-9:
        return plan, term, status
    details["fallback"] = "warm start (the method's plan was worth less)"
    if term == Termination.OPTIMAL:
        term = Termination.UNKNOWN
    return init, term, SolutionStatus.FEASIBLE


def _run_method(
    instance: Instance, opts: MilpOptions, init: Plan | None, timer: Timer,
    split: Split | None, cold: bool,
) -> tuple[Plan | None, Termination, SolutionStatus, float | None,
           dict[str, Any]]:
    """The chosen method's plan, termination, status, bound and details."""
    if opts.robust and _by_capture_components(opts, split):
        assert split is not None
        if not opts.risk_split:
            plan, out = solve_robust_components(instance, opts, init, timer,
                                                split)
        elif opts.risk_rounds == "on":
            plan, out = solve_risk_components(
                instance, opts, init, timer, split,
                _scenario_round(opts, split))
        else:
            plan, out = solve_robust(instance, opts, init, timer)
        return plan, out.termination, out.status, out.bound, out.details
    if opts.robust:
        plan, out = solve_robust(instance, opts, init, timer)
        return plan, out.termination, out.status, out.bound, out.details
    if opts.method == "direct":
        plan, out = solve_direct(instance, opts, init, timer, split, cold)
        return plan, out.termination, out.status, out.bound, out.details
    if opts.method == "lagrangian-fixing":
        fx = solve_lagrangian_fixing(instance, opts, init, timer)
        return fx.plan, fx.termination, fx.status, fx.bound, fx.details
    dec = solve_decomposed(instance, opts, init, timer)
    return dec.plan, dec.termination, dec.status, dec.bound, dec.details


def _scenario_round(opts: MilpOptions, split: Split) -> DaySolver:
    """A round of the risk objectives' scenario subsets: its day's
    expected-reward start (the round's weights in ``p``) with backups,
    then one capture MILP per component, all within the round's clock."""
    sub = replace(opts, objective=("scenario" if opts.max_per_target > 1
                                   else "expected"))

    def run(day: Instance, init: Plan,
            timer: Timer) -> tuple[Plan, HighsOutcome]:
        round_opts = replace(sub, time_limit=max(timer.remaining, 0.0))
        # the expected-reward run plans one collect per target: it starts
        # from each target's best collect of the plan (the backups come
        # back by insertion after it)
        primary = Plan(repair(init.collects,
                              day.collects.target.astype("int64"),
                              day.collect_reward * day.p))
        start = _expected_start(day, round_opts, primary, timer, {}, split)
        return solve_robust_components(day, round_opts, start, timer, split)

    return run


def _by_capture_components(opts: MilpOptions, split: Split | None) -> bool:
    """Whether the robust objective runs one capture MILP per conflict
    component: the scenario mean with backups, or the risk objectives by
    scenario subsets, on a day that splits."""
    return ((opts.capture_split or opts.risk_split) and split is not None
            and split.count > 1)


def _value(instance: Instance, opts: MilpOptions, plan: Plan) -> float:
    """The objective of ``plan``: its collects' weights, or for the
    robust objectives the scorer's scenario value."""
    if opts.robust:
        return robust_value(instance, plan, opts)
    return float(collect_weights(instance, opts.objective)[
        plan.collects].sum())


def _expected_start(instance: Instance, opts: MilpOptions, init: Plan | None,
                    timer: Timer, details: dict[str, Any],
                    split: Split | None = None) -> Plan | None:
    """The warm start of a robust objective: the expected-reward plan (one
    collect per target) by the usual method, within
    :data:`ROBUST_FIRST_SHARE` of the limit (:data:`ROBUST_ALONE_SHARE`
    where the rest cannot pay for the capture model,
    :func:`~.methods.robust.split_start_share` where the capture MILPs
    of the scenario mean are one per component of ``split``, which the
    expected-reward run reuses, :data:`~.methods.risk.RISK_START_SHARE`
    where the risk objectives run by scenario subsets), or ``init`` where that is worth more. It is feasible for
    every robust objective, equals the scenario optimum without backups,
    and the whole-day capture MILP improves it far more slowly than the
    components and the Lagrangian bound find it."""
    share = ROBUST_FIRST_SHARE
    if _by_capture_components(opts, split) and opts.risk_split:
        share = RISK_START_SHARE
    elif _by_capture_components(opts, split):
        assert split is not None
        share = split_start_share(instance, split, opts.time_limit)
    elif (1.0 - share) * opts.time_limit < (
            CAPTURE_BUILD_S_PER_COLLECT * instance.num_collects):
        share = ROBUST_ALONE_SHARE
    budget = min(share * opts.time_limit, timer.remaining)
    sub = replace(opts, objective="expected", max_per_target=1,
                  method=auto_method(opts.frontend, instance.num_collects),
                  time_limit=budget)
    clock = Timer(budget)
    if split is None or sub.method != "direct":
        split = _split(instance, sub, clock)
    cold = split is not None and real_split(instance, split)
    start = init if init is not None else _warm_start(instance, sub, split,
                                                       cold, clock)
    plan, term, _, _, _ = _run_method(instance, sub, start, clock, split,
                                      cold)
    details["expected_start"] = {"termination": term.value,
                                 "runtime": round(clock.elapsed, 3)}
    if plan is None:
        return init
    if init is not None and robust_value(instance, init, opts) > \
            robust_value(instance, plan, opts):
        plan = init
    if opts.max_per_target > 1:
        # the backups that fit in the plan's gaps, greedily: on big days
        # the capture MILP has no time to find them itself
        before = len(plan)
        plan = insert_backups(instance, plan, opts.max_per_target,
                              opts.objective, opts.cvar_alpha,
                              opts.risk_weight,
                              deadline=time.monotonic() + timer.remaining)
        details["expected_start"]["backups_inserted"] = len(plan) - before
    return plan


def _checked_bound(instance: Instance, opts: MilpOptions, plan: Plan,
                   bound: float | None) -> float | None:
    """``bound``, or None where it is not finite or lies below ``plan``
    (no bound of a maximisation)."""
    if bound is None or not math.isfinite(bound):
        return None
    value = _value(instance, opts, plan)
    return bound if bound >= value - 1e-6 * max(1.0, abs(bound)) else None


def engines_used(details: Mapping[str, Any]) -> set[str]:
    """The engines (``"highs"``, ``"cpsat"``) that ran, from a milp
    Result's details: the component runs, else the one model's engine,
    else the front end's (pyomo and cvxpy run HiGHS).

    Examples
    --------
    >>> sorted(engines_used({"frontend": "highs", "component_runs": [
    ...     {"engine": "cpsat", "termination": "optimal"},
    ...     {"termination": "skipped"}]}))
    ['cpsat']
    """
    used = {r.get("engine", "highs")
            for r in details.get("component_runs", ())
            if r.get("termination") != "skipped"}
    if not used:
        engine = details.get("engine", details.get("frontend", "highs"))
        used.add("cpsat" if engine == "cpsat" else "highs")
    return used


def _version(details: Mapping[str, Any]) -> str:
    """The versions of the engines that ran (HiGHS, CP-SAT or both)."""
    used = engines_used(details)
    names = [highs_version()] if "highs" in used else []
    if "cpsat" in used:
        names.append(cpsat_version())
    return " + ".join(names)


@register
class MilpSolver(SolverBase):
    """MILP planner (HiGHS): pairwise, clique or flow formulation."""

    name = "milp"
    description = (
        "MILP (HiGHS; CP-SAT for small dense components): pairwise, "
        "clique (strong) or flow formulation; "
        "nominal/expected/scenario objective; one MILP per conflict "
        "component; rolling/LNS/Lagrangian fixing for big days"
    )
    default_frontend: ClassVar[str] = "highs"
    options = {
        # clique by default: half the size of the pair rows on dense days,
        # and a tighter LP (docs/milp.md)
        "formulation": Option(
            str, "clique", "pairwise (the paper's pair rows) | clique "
            "(window-pair cliques: tight LP, solved in seconds) | strong "
            "(= clique) | flow (unit flow on the compact network: the "
            "tightest LP, slow to solve)",
            choices=FORMULATIONS),
        "objective": Option(
            str, "expected", "nominal | expected | scenario (sample "
            "average over the planning scenarios) | cvar (mean of the "
            "worst cvar_alpha share) | mean-risk (mean + risk_weight x "
            "CVaR); with backups the scenario mean is one capture MILP "
            "per conflict component, a risk objective one over the day "
            "(method direct)",
            choices=OBJECTIVES),
        "presolve": Option(
            str, "auto", "HiGHS presolve: auto (off above "
            f"{PRESOLVE_MAX_NONZEROS:,} nonzeros or "
            f"{PRESOLVE_MAX_NONZEROS_PER_COLUMN} per column) | on | off",
            choices=("auto", "on", "off")),
        "frontend": Option(
            str, "", "highs (matrix to highspy) | cpsat (OR-Tools CP-SAT) "
            "| pyomo | cvxpy (default: highs; cvxpy for milp-cvxpy)",
            choices=("", *FRONTENDS)),
        "engine": Option(
            str, "auto", "engine of the component MILPs, of an unsplit "
            "day's MILP and of the LNS windows, highs front end: auto "
            f"(models of at most {CPSAT_MAX_COLLECTS:,} collects with "
            f"{CPSAT_MIN_DENSITY:g} or more conflict pairs per collect: "
            "CP-SAT, else HiGHS; windows: CP-SAT in lagrangian-fixing, "
            "else HiGHS) | highs | cpsat",
            choices=ENGINES),
        "method": Option(
            str, "auto", "auto | direct | rolling | lns | lagrangian-fixing "
            f"(auto, highs front end: direct up to {AUTO_DIRECT_MAX}, "
            f"lagrangian-fixing up to {FIX_AUTO_MAX} "
            f"collects, else lns; other front ends: always direct, one "
            f"model through them, whose build alone takes minutes above "
            f"{DIRECT_MAX_COLLECTS:,} collects; the other methods need the "
            f"highs front end)", choices=METHODS),
        "export": Option(
            str, "", "write the full model to this .lp or .mps path"),
        "risk_rounds": Option(
            str, "on", "cvar and mean-risk on a day that splits: on "
            "(rounds of scenario subsets, one capture MILP per component "
            "each, then the whole-day capture MILP) | off (the whole-day "
            "capture MILP)", choices=("on", "off")),
        "components": Option(
            bool, True, "direct, highs front end: one MILP per component "
            "of the conflict graph between targets (exact: no collect of "
            "one conflicts with a collect of another; with backups for "
            "the scenario mean too, not for the risk objectives)"),
        "warm_start": Option(
            bool, True, "start from the best of greedy, the paper's "
            "graph plan and the repaired longest chain, polished by "
            "iterated ejection local search (at "
            "most a quarter of the time limit for one MILP, a tenth for "
            "decompositions), when no initial_plan"),
        "polish_kicks": Option(
            int, 200, "warm start: kicks of the iterated ejection search "
            "after its first polish (0: polish only)",
            check=lambda v: v >= 0, check_msg="must be >= 0"),
        "block": Option(
            float, 5700.0, "decomposition time block, s (about one orbit)",
            check=lambda v: v > 0, check_msg="must be > 0 s"),
        "lns_formulation": Option(
            str, "", "model of the LNS windows: pairwise | clique | flow "
            "(default: flow for method lns, the dense engine-made days; "
            "clique, or pairwise where formulation is pairwise, for "
            "lagrangian-fixing)",
            choices=("", "pairwise", "clique", "strong", "flow")),
        "lns_collects": Option(
            int, LNS_COLLECTS, "most collects in one LNS window",
            check=lambda v: v >= 1, check_msg="must be >= 1"),
        "lns_time": Option(
            float, 0.0, "time limit of each LNS window's MILP, s (0: "
            f"{LNS_FLOW_SUB_S:g} s for flow windows, {LNS_SUB_S:g} s "
            "for the others)",
            check=lambda v: v >= 0, check_msg="must be >= 0 s"),
        "overlap": Option(
            float, 600.0, "rolling horizon look-ahead past each block, s",
            check=lambda v: v >= 0, check_msg="must be >= 0 s"),
        "bound": Option(
            str, "lagrangian", "global bound for decomposition: lagrangian "
            "(subgradient, compact longest path) | lp (flow LP by IPM) | "
            "none", choices=("lagrangian", "lp", "none")),
        "fix_iterations": Option(
            int, 200, "lagrangian-fixing: subgradient steps (longest "
            "paths) for the multipliers", check=lambda v: v >= 1,
            check_msg="must be >= 1"),
        "fix_multipliers": Option(
            str, "subgradient", "lagrangian-fixing: subgradient (from the "
            "trivial bound) | lp (target duals of the flow LP by IPM, "
            "then subgradient)", choices=("subgradient", "lp")),
        "fix_level_collects": Option(
            int, 8_000, "lagrangian-fixing: first level MILP above the "
            "incumbent holds at most this many collects (doubling)",
            check=lambda v: v >= 1, check_msg="must be >= 1"),
        "fix_collects": Option(
            int, FIX_MAX_COLLECTS, "lagrangian-fixing: largest reduced "
            "MILP (more survivors: LNS over them and fix again)",
            check=lambda v: v >= 1, check_msg="must be >= 1"),
        **BACKUP_OPTIONS,
        **RISK_OPTIONS,
    }

    def available(self) -> bool:
        return importlib.util.find_spec("highspy") is not None

    #: Options this solver does not offer, at these values.
    fixed: ClassVar[Mapping[str, Any]] = {}

    def _asked(self, params: SolveParams) -> dict[str, Any]:
        """``params``'s options over the milp table's defaults, the
        class's fixed ones over both."""
        full = {k: o.default for k, o in MilpSolver.options.items()}
        full.update(params.options)
        full.update(self.fixed)
        return full

    def milp_options(self, instance: Instance, params: SolveParams,
                     plans_onboard: bool | None = None) -> MilpOptions:
        """The resolved options of one solve: ``params``'s own, then the
        class's fixed ones, then the milp table's defaults
        (``plans_onboard``: :meth:`plans_onboard`, when already known)."""
        full = self._asked(params)
        if plans_onboard is None:
            plans_onboard = self.plans_onboard(instance, params)
        if plans_onboard and full["method"] == "auto":
            # the resource rows couple the whole day: one model
            full["method"] = "direct"
        return MilpOptions.from_params(replace(params, options=full),
                                       self.default_frontend,
                                       instance.num_collects)

    def onboard_reason(self, instance: Instance, params: SolveParams
                       ) -> str | None:
        """Why this solve does not plan the instance's onboard resources
        in the MILP (``None``: it does, or there are none)."""
        if not models_resources(instance):
            return None
        full = self._asked(params)
        opts = MilpOptions.from_params(replace(params, options=full),
                                       self.default_frontend,
                                       instance.num_collects)
        return unplanned_reason(opts, full["method"], instance)

    def plans_onboard(self, instance: Instance, params: SolveParams) -> bool:
        """Whether the MILP plans the onboard resources itself."""
        return models_resources(instance) and \
            self.onboard_reason(instance, params) is None

    def solve(self, instance: Instance, params: SolveParams) -> Result:
        # one clock from the call to the Result: every stage watches it
        timer = Timer(params.time_limit)
        why = self.onboard_reason(instance, params)
        planned = models_resources(instance) and why is None
        opts = self.milp_options(instance, params, plans_onboard=planned)
        if planned:
            return self._solve_onboard(instance, params, opts, timer)
        split = (_split(instance, opts, timer) if not opts.robust
                 or opts.capture_split or opts.risk_split else None)
        cold = (not opts.robust and split is not None
                and real_split(instance, split))
        init = params.initial_plan
        details: dict[str, Any] = {
            "formulation": opts.formulation, "objective": opts.objective,
            "frontend": opts.frontend, "method": opts.method,
        }
        if why is not None:
            # make_result flies the plan (schedule_downlinks)
            details["resources"] = f"not in the MILP: {why}"
            if self._asked(params)["method"] == "auto" and \
                    opts.frontend == "highs" and not opts.robust:
                # the day's bound from its storage and downlinks, far
                # below the collect-only one where they limit the day
                through = None
                if instance.num_collects <= THROUGHPUT_MAX_COLLECTS:
                    through, details["throughput_bound"] = throughput_bound(
                        instance, opts, THROUGHPUT_SHARE * timer.remaining)
                else:
                    details["throughput_bound"] = (
                        f"skipped: {instance.num_collects:,} collects, above "
                        f"{THROUGHPUT_MAX_COLLECTS:,}")
                return self._searched(instance, params, opts, timer,
                                      through, details)
        if opts.robust and opts.warm_start:
            init = _expected_start(instance, opts, init, timer, details,
                                   split)
        elif init is None and opts.warm_start:
            init = _warm_start(instance, opts, split, cold, timer)
        if opts.export:
            b = build(instance, opts.formulation, opts.objective,
                      max_per_target=opts.max_per_target,
                      alpha=opts.cvar_alpha, risk_weight=opts.risk_weight)
            details["export"] = str(write_model(b.model, Path(opts.export)))
        plan, term, status, bound, more = _run_method(
            instance, opts, init, timer, split, cold)
        details.update(more)
        if plan is None:
            plan = Plan([])
            status = SolutionStatus.NONE if init is None else status
        plan, term, status = _not_below_start(instance, opts, plan, init,
                                              term, status, details)
        bound = _checked_bound(instance, opts, plan, bound)
        return make_result(
            self.name, instance, plan,
            objective_kind=opts.objective, termination=term, status=status,
            bound=bound, runtime=timer.elapsed, params=params,
            solver_version=_version(details), details=details,
        )

    def _searched(self, instance: Instance, params: SolveParams,
                  opts: MilpOptions, timer: Timer, through: float | None,
                  details: dict[str, Any]) -> Result:
        """A day whose resource rows are too big for one model: the
        plan of the resource-aware search in the time left (its
        collects and downlinks keep every rule), the bound the least of
        the throughput bound and the trivial one."""
        plan = searched_plan(instance, 0.9 * timer.remaining)
        details["plan_source"] = "resource search (mdp)"
        bound = trivial_bound(instance, opts.objective)
        details["bound_source"] = "targets"
        if through is not None and through < bound:
            bound, details["bound_source"] = through, "throughput"
        bound = _checked_bound(instance, opts, plan, bound)
        details["downlinks"] = {"scheduled": int(plan.downlinks.size),
                                "collects_dropped": 0}
        return make_result(
            self.name, instance, plan,
            objective_kind=opts.objective,
            termination=Termination.HEURISTIC,
            status=SolutionStatus.FEASIBLE, bound=bound,
            runtime=timer.elapsed, params=params,
            solver_version=_version(details), details=details,
            resources_planned=True,
        )

    def _solve_onboard(self, instance: Instance, params: SolveParams,
                       opts: MilpOptions, timer: Timer) -> Result:
        """One MILP with the onboard resources planned in it
        (:mod:`.methods.onboard`): the warm start made flyable, the plan
        returned with its downlinks."""
        init = params.initial_plan
        details: dict[str, Any] = {
            "formulation": opts.formulation, "objective": opts.objective,
            "frontend": opts.frontend, "method": opts.method,
        }
        if init is None and opts.warm_start:
            init = _warm_start(instance, opts, None, False, timer)
        if init is not None:
            init = flyable_start(instance, init)
        if opts.export:
            b = build(instance, opts.formulation, opts.objective,
                      onboard=True)
            details["export"] = str(write_model(b.model, Path(opts.export)))
        plan, out = solve_onboard(instance, opts, init, timer)
        details.update(out.details)
        term, status = out.termination, out.status
        if plan is None:
            plan = Plan([])
            status = SolutionStatus.NONE
        bound = _checked_bound(instance, opts, plan, out.bound)
        # the MILP takes the downlinks itself: the repair drops nothing
        details["downlinks"] = {"scheduled": int(plan.downlinks.size),
                                "collects_dropped": 0}
        return make_result(
            self.name, instance, plan,
            objective_kind=opts.objective, termination=term, status=status,
            bound=bound, runtime=timer.elapsed, params=params,
            solver_version=_version(details), details=details,
            resources_planned=True,
        )


@register
class MilpCvxpySolver(MilpSolver):
    """The ``milp`` solver with the cvxpy front end by default."""

    name = "milp-cvxpy"
    description = (
        "the milp model through cvxpy (HiGHS backend), for cross-checks"
    )
    default_frontend: ClassVar[str] = "cvxpy"
    options = dict(MilpSolver.options)

    def available(self) -> bool:
        return importlib.util.find_spec("cvxpy") is not None


@register
class MilpFixingSolver(MilpSolver):
    """The ``milp`` solver with ``method="lagrangian-fixing"`` by default."""

    name = "milp-fixing"
    description = (
        "milp with Lagrangian variable fixing: multipliers, collects no "
        "better plan can use removed, exact MILP over the rest"
    )
    options = {
        **MilpSolver.options,
        "method": Option(
            str, "lagrangian-fixing", MilpSolver.options["method"].help,
            choices=METHODS),
    }


@register
class CpsatSolver(MilpSolver):
    """The milp models solved by OR-Tools CP-SAT: one model per conflict
    component, from the same warm start and Lagrangian bound."""

    name = "cpsat"
    description = (
        "CP-SAT (OR-Tools): the milp models (clique by default) solved "
        "by constraint programming with clause learning; one model per "
        "conflict component; threads are its search workers"
    )
    default_frontend: ClassVar[str] = "cpsat"
    fixed: ClassVar[Mapping[str, Any]] = {
        "frontend": "cpsat", "method": "direct", "engine": "cpsat"}
    options = {
        "formulation": Option(
            str, "clique", "pairwise (the paper's pair rows) | clique "
            "(window-pair cliques, as at_most_one constraints) | strong "
            "(= clique) | flow (unit flow on the compact network)",
            choices=FORMULATIONS),
        "objective": MilpSolver.options["objective"],
        **BACKUP_OPTIONS,
        **RISK_OPTIONS,
        "components": Option(
            bool, True, "one model per component of the conflict graph "
            "between targets (exact)"),
        "warm_start": Option(
            bool, True, "start from the best of greedy, the paper's "
            "graph plan and the repaired longest chain, polished by "
            "iterated ejection search (at most 5 % of the time limit), "
            "given to CP-SAT as its solution hint and kept as the floor, "
            "when no initial_plan"),
        "polish_kicks": MilpSolver.options["polish_kicks"],
        "export": MilpSolver.options["export"],
    }

    def available(self) -> bool:
        return cpsat_available()
