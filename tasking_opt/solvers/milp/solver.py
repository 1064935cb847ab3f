"""The ``milp`` solver classes: options, dispatch, Result."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from ...exceptions import SolverError
from ...instance import Instance
from ...plan import Plan
from ..base import (
    OBJECTIVES,
    Option,
    Result,
    SolutionStatus,
    SolveParams,
    Termination,
    Timer,
    collect_weights,
    make_result,
    register,
    target_best,
    trivial_bound,
)
from ..heuristics.warm_start import heuristic_plan
from ..paths.lagrangian import (
    Multipliers,
    lagrangian_bound,
    merged,
    ng_subgradient,
)
from ..paths.values import PathValues, meets
from .backends.highs import (
    EXIT_S,
    FEASIBILITY_JUMP_S_PER_NONZERO,
    PRESOLVE_MAX_NONZEROS,
    PRESOLVE_MAX_NONZEROS_PER_COLUMN,
    HighsOutcome,
    highs_version,
    solve_highs,
    write_model,
)
from .formulations.build import FORMULATIONS, build
from .methods.decompose import LNS_COLLECTS, LNS_FLOW_SUB_S, LNS_SUB_S

__all__ = [
    "DIRECT_MAX_COLLECTS", "MilpCvxpySolver", "MilpFixingSolver", "MilpSolver",
]

# Up to this many collects one MILP is the method of choice (measured: the
# 27.6k-collect 1200-target day is proven optimal in 25-50 s by pairwise);
# the 115k-collect 5000-target day is left to decomposition (the issue's
# HiGHS trial stalled at a 120 % gap after 600 s), so auto switches to lns.
DIRECT_MAX_COLLECTS = 60_000
# lagrangian-fixing decides the instance by one MILP up to this many
# surviving collects: the synthetic 1200-target day (27.6k) is proven in
# ~45 s that way, while on the engine-made 600-target day (32k collects,
# 2.3 M pair rows) HiGHS overruns the time limit in presolve, and LNS with
# target moves reaches the trivial bound instead.
FIX_MAX_COLLECTS = 30_000
# auto uses lagrangian-fixing up to this many collects (the 5,000-target
# day, 114,645); the one run on the 17,000-target day (387,262 collects)
# was killed by the OOM killer at 24 GB after its first LNS round, so
# auto keeps lns there until that is understood.
FIX_AUTO_MAX = 200_000
# One MILP first spends this share of its budget (at most LAGRANGIAN_MAX_S)
# on the Lagrangian dual of the target rows (the flow LP's value, 0.01 s a
# step on a 1200-target day): on the engine-made 1200-target day at 5000 m
# it gives 1023.3 in 4.7 s where HiGHS's bound after 60 s is 1040.9; where
# the dual sits at the trivial bound (1000 m) it stops after ~50 steps.
LAGRANGIAN_SHARE = 0.05
LAGRANGIAN_MAX_S = 30.0
# ... then, while the warm start is more than NG_DIRECT_GAP below that
# bound and the bound that far below the trivial one, this share of the
# time left goes to the ng relaxation from its multipliers (its
# gap-filled paths are the MILP's start where they are better). Engine
# 1200-target day at 5000 m, 60 s: 991.7-994.8 / 1022.7-1022.8 with it,
# 979.3-982.8 / 1026.0-1028.2 without; at 1000 m and 2500 m, where the
# dual sits at the trivial bound, it only took the time the proof needs
# (1069.9 / 1073.5 instead of proven 1073.4)
NG_DIRECT_GAP = 0.02
NG_DIRECT_SHARE = 0.25
# auto (highs front end) solves one MILP up to this many collects: with the
# clique model and presolve off on big models, HiGHS's feasibility jump and
# root proved the engine-made 600-target day at 2500 m optimal in 94 s
# (lagrangian-fixing: 0.47 % gap at 120 s) and reached 0.23 % on the
# 1200-target day (64,712 collects; fixing: 4.0 %)
AUTO_DIRECT_MAX = 80_000
# One thread of HiGHS needs about this long per nonzero to finish its root
# (LP, then cut separation, which calls no interrupt callback): measured on
# the engine-made 1200-target day at 5000 m (clique model, 14.4 M
# nonzeros), root LP 20 s and cuts to 32 s; at 1000 m still at the root
# (no node) after 37.7 s. With less time left after the build, HiGHS
# cannot improve the warm start and overruns the limit (61-68 s for 60 s),
# so the time goes to more kicks of the ejection search.
ROOT_S_PER_NONZERO = 4e-6
# Polish share of the warm start where the day splits into two or more
# conflict components of several targets: each component's first MILP
# starts cold, so the polished plan is only the floor (engine-made
# 1200-target day at 1000 m, 60 s: the 559-target component then gets
# the ~50 s its proof takes)
SPLIT_POLISH_SHARE = 0.05
# ... when no component holds more than this share of the targets (the
# engine-made 600- and 1200-target days: 51 % and 52 %)
SPLIT_MAX_SHARE = 0.8
# Target LNS after the component MILPs: region sizes (collects) of its
# passes and each neighbourhood's time limit, s (engine-made 1200-target
# day: a neighbourhood of 600 collects solves in 0.1-2.4 s; the move that
# proves it, a 600-collect blocked move, took 1.6-2.35 s across sessions:
# at 2 s some 60-s runs stopped at 1073.0 / 1073.4, at 4 s they prove it)
TARGET_MOVE_REGIONS = (150, 600, 1500)
# ... and the share of the time limit kept for it: HiGHS's first run on
# the engine-made 1200-target day's 559-target component found 557.4 of
# 558.4 by its feasibility jump in ~12 s, then the rest only after ~52 s;
# from there the target moves need a few seconds
TARGET_MOVE_SHARE = 0.2
TARGET_MOVE_SUB_S = 4.0
FRONTENDS = ("highs", "pyomo", "cvxpy")
METHODS = ("auto", "direct", "rolling", "lns", "lagrangian-fixing")


def _splits(
    instance: Instance, split: tuple[int, NDArray[np.int64], NDArray[np.int64]]
) -> bool:
    """Whether the day splits for real: two or more components of several
    targets, none with more than :data:`SPLIT_MAX_SHARE` of the targets
    (one giant component is solved like one MILP, from the warm start)."""
    n, label, _ = split
    if n <= 1:
        return False
    have = np.unique(instance.collects.target)
    size = np.bincount(label[have], minlength=n)
    return bool(int((size > 1).sum()) >= 2
                and size.max() <= SPLIT_MAX_SHARE * have.shape[0])


def run_frontend(
    frontend: str, model: Any, params: SolveParams, time_limit: float,
    warm: Any = None, gap: float | None = None,
) -> HighsOutcome:
    """Solve a :class:`~.model.LinearModel` with the chosen front end."""
    kw = {
        "time_limit": time_limit,
        "gap": params.gap if gap is None else gap,
        "threads": params.threads, "seed": params.seed,
        "verbose": params.verbose,
    }
    if frontend == "highs":
        return solve_highs(model, warm_start=warm,
                           presolve=params.options.get("presolve", "auto"),
                           **kw)
    if frontend == "pyomo":
        from .backends.pyomo import solve_pyomo

        return solve_pyomo(model, **kw)
    from .backends.cvxpy import solve_cvxpy

    return solve_cvxpy(model, **kw)


def _lagrangian(
    instance: Instance, w: NDArray[np.float64], lower: float,
    time_limit: float, ng_time: float = 0.0,
) -> Multipliers:
    """The Lagrangian dual of the target rows within ``time_limit`` s.

    Subgradient from the trivial bound's multipliers (every target at its
    best weight ``w``), Polyak steps aimed at ``lower`` (the warm start's
    value); valid for every objective (the scenario objective has the
    expected weights). Where the gap to ``lower`` is still above
    ``NG_DIRECT_GAP`` and the bound is that far below the trivial one
    (the relaxation binds), the ng relaxation goes on from those
    multipliers for ``ng_time`` s (gap-filled plans).
    """
    tgt = instance.collects.target.astype(np.int64)
    wmax = target_best(tgt, w, instance.num_targets)
    lag = lagrangian_bound(
        instance, w, lower=lower, iterations=100_000,
        time_limit=time_limit, lam0=wmax, theta=1.0,
        patience=10,
        # no gap filling: in the few seconds direct gives the dual, the
        # fills cost steps (engine 1200-target day at 5000 m, 60 s: bound
        # 1033.1 with them, 1021.0 without)
        fill=False,
    )
    lower = max(lower, lag.plan_value)
    trivial = float(wmax.sum())
    if (ng_time > 0 and lag.bound - lower > NG_DIRECT_GAP * abs(lag.bound)
            and lag.bound < trivial - NG_DIRECT_GAP * abs(trivial)):
        lag = merged(lag, ng_subgradient(instance, PathValues(instance), w,
                                         lag.lam, lower, ng_time))
    return lag


def _target_moves(
    instance: Instance, params: SolveParams, o: dict[str, Any], plan: Plan,
    timer: Timer, bound: float, focus: NDArray[np.bool_] | None,
) -> tuple[Plan, int]:
    """Target LNS (:func:`.decompose.target_lns`) on the ``focus`` targets
    until the plan meets ``bound``, the passes end or half the time left
    is spent.

    Engine-made 1200-target day at 1000 m, from a 60-s run's plan 1072.3
    (one target left out, one below its best): regions of 150, 300 and 600
    collects, the last with the left-out target's neighbours free to move
    to another pass, reach the optimum 1073.4 in 7.4 s (150 and 600
    only: 4.5 s).
    """
    from .methods.decompose import _Day, target_lns

    day = _Day(instance, o["objective"], params)
    # half the time left at most: the rest goes to kicks (on the
    # 5000-m days, far from the bound, the moves keep finding some)
    got, moved = target_lns(
        day, np.asarray(plan.collects, dtype=np.int64), timer,
        timer.elapsed + 0.5 * (timer.remaining - EXIT_S),
        sizes=TARGET_MOVE_REGIONS,
        sub_time=TARGET_MOVE_SUB_S, focus=focus, stop_at=bound)
    return Plan(got), moved


def _kicks_instead(
    instance: Instance, w: NDArray[np.float64], init: Plan,
    params: SolveParams, left: float, lag: Multipliers,
    bound: float = math.inf, focus: NDArray[np.bool_] | None = None,
) -> tuple[Plan, HighsOutcome]:
    """Spend ``left`` s on ejection kicks where HiGHS cannot end its root.

    The kicks follow one seeded sequence; the clock decides only how many
    run, and they stop once the plan meets ``bound`` (or the Lagrangian
    bound). Only the ``focus`` targets' part of the plan is kicked
    (default all). The bound reported is the Lagrangian one; the outcome
    holds no column vector (no model was solved).
    """
    from ..heuristics.local_search import iterated_ejection

    plan = iterated_ejection(
        instance, init, w, kicks=2**31, seed=params.seed + 1,
        time_limit=max(left - EXIT_S, 0.0), stop_at=min(bound, lag.bound),
        focus=focus)
    val = float(w[plan.collects].sum())
    return plan, HighsOutcome(
        Termination.TIME_LIMIT, SolutionStatus.FEASIBLE, None, val,
        lag.bound, left,
        {"bound_source": "lagrangian", "highs_skipped": True,
         "lagrangian_bound": round(lag.bound, 6),
         "lagrangian_iterations": lag.iterations,
         "ng_iterations": lag.ng_iterations})


@register
class MilpSolver:
    """MILP planner (HiGHS): pairwise, clique or flow formulation."""

    name: ClassVar[str] = "milp"
    description: ClassVar[str] = (
        "MILP (HiGHS): pairwise, clique (strong) or flow formulation; "
        "nominal/expected/scenario objective; one MILP per conflict "
        "component; rolling/LNS/Lagrangian fixing for big days"
    )
    default_frontend: ClassVar[str] = "highs"
    options: ClassVar[dict[str, Option]] = {
        # clique is the default: on the engine-made days its model is 2x
        # smaller than the pair rows and HiGHS solves it (pairwise: stuck
        # in presolve); on the sparse synthetic 1200-target day pairwise
        # is a little faster (25 s against 32 s, docs/milp.md)
        "formulation": Option(
            str, "clique", "pairwise (the paper's pair rows) | clique "
            "(window-pair cliques: tight LP, solved in seconds) | strong "
            "(= clique) | flow (unit flow on the compact network: the "
            "tightest LP, slow to solve)",
            choices=FORMULATIONS),
        "objective": Option(
            str, "expected", "nominal | expected | scenario",
            choices=OBJECTIVES),
        "presolve": Option(
            str, "auto", "HiGHS presolve: auto (off above "
            f"{PRESOLVE_MAX_NONZEROS:,} nonzeros or "
            f"{PRESOLVE_MAX_NONZEROS_PER_COLUMN} per column) | on | off",
            choices=("auto", "on", "off")),
        "frontend": Option(
            str, "", "highs (matrix to highspy) | pyomo | cvxpy "
            "(default: highs; cvxpy for milp-cvxpy)",
            choices=("", *FRONTENDS)),
        "method": Option(
            str, "auto", "auto | direct | rolling | lns | lagrangian-fixing "
            f"(auto, highs front end: direct up to {AUTO_DIRECT_MAX}, "
            f"lagrangian-fixing up to {FIX_AUTO_MAX} "
            f"collects, else lns; other front ends: direct up to "
            f"{DIRECT_MAX_COLLECTS}, else lns)", choices=METHODS),
        "export": Option(
            str, "", "write the full model to this .lp or .mps path"),
        "components": Option(
            bool, True, "direct, highs front end: one MILP per component "
            "of the conflict graph between targets (exact: no collect of "
            "one conflicts with a collect of another)"),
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
    }

    def available(self) -> bool:
        return importlib.util.find_spec("highspy") is not None

    def solve(self, instance: Instance, params: SolveParams) -> Result:
        timer = Timer(params.time_limit)
        o = dict(params.options)
        frontend = o["frontend"] or self.default_frontend
        method = o["method"]
        if method == "auto":
            # measured (docs/milp.md): one clique MILP proves the
            # synthetic 1200-target day in 32 s and the engine-made
            # 600-target day (2500 m) in 94 s, 0.23 % on the 1200-target
            # one; lagrangian-fixing bounds the 5,000-target day; the other
            # front ends only pass one model
            n = instance.num_collects
            if frontend == "highs":
                method = (
                    "direct" if n <= AUTO_DIRECT_MAX
                    else "lagrangian-fixing" if n <= FIX_AUTO_MAX
                    else "lns"
                )
            else:
                method = "direct" if n <= DIRECT_MAX_COLLECTS else "lns"
        if method != "direct" and frontend != "highs":
            raise SolverError(
                f"method {method!r} needs frontend 'highs', got {frontend!r}"
            )
        split = None
        if method == "direct" and frontend == "highs" and o["components"]:
            from .methods.components import target_components

            split = target_components(instance)
        cold = split is not None and _splits(instance, split)
        init = params.initial_plan
        if init is None and o["warm_start"]:
            # the polish gets at most a quarter of the budget for one
            # MILP (on the engine-made 1200-target day HiGHS's root and
            # 40 s of branching did not improve the start), a tenth
            # for the decompositions (on the 5,000-target day one pass
            # takes minutes, and the bound needs the time), and
            # SPLIT_POLISH_SHARE where the day splits (HiGHS starts each
            # component cold; the polished plan is only the floor)
            share = 0.25 if method == "direct" else 0.1
            focus = None
            if cold:
                from .methods.components import unfit_targets

                share = SPLIT_POLISH_SHARE
                # the polish goes to the components too big for a MILP in
                # the limit (engine 1200-target day, 60 s: the
                # 476-target one, whose plan is then the polish's)
                focus = unfit_targets(
                    instance, split[1], split[0], split[2],
                    ROOT_S_PER_NONZERO + FEASIBILITY_JUMP_S_PER_NONZERO,
                    params.time_limit)
            init = heuristic_plan(
                instance, o["objective"],
                polish_time=share * params.time_limit,
                kicks=o["polish_kicks"], seed=params.seed,
                # the paper's graph (5.6 s on the engine 1200-target day)
                # is left out where HiGHS starts the components cold
                paper_graph=not cold, focus=focus)
        details: dict[str, Any] = {
            "formulation": o["formulation"], "objective": o["objective"],
            "frontend": frontend, "method": method,
        }
        if o["export"]:
            b = build(instance, o["formulation"], o["objective"])
            path = write_model(b.model, Path(o["export"]))
            details["export"] = str(path)
        if method == "direct":
            plan, out = self._direct(instance, params, o, frontend, init,
                                     timer, split, cold)
            term, status, bound = out.termination, out.status, out.bound
            details.update(out.details)
        elif method == "lagrangian-fixing":
            from .methods.fixing import solve_lagrangian_fixing

            fx = solve_lagrangian_fixing(instance, params, init, timer)
            plan, term, status, bound = (
                fx.plan, fx.termination, fx.status, fx.bound
            )
            details.update(fx.details)
        else:
            from .methods.decompose import solve_decomposed

            dec = solve_decomposed(instance, params, method, init, timer)
            plan, term, status, bound = (
                dec.plan, dec.termination, dec.status, dec.bound
            )
            details.update(dec.details)
        if plan is None:
            plan = Plan([])
            status = SolutionStatus.NONE if init is None else status
        return make_result(
            self.name, instance, plan,
            objective_kind=o["objective"], termination=term, status=status,
            bound=bound, runtime=timer.elapsed, params=params,
            solver_version=highs_version(), details=details,
        )

    def _direct(
        self, instance: Instance, params: SolveParams, o: dict[str, Any],
        frontend: str, init: Plan | None, timer: Timer,
        split: tuple[int, NDArray[np.int64], NDArray[np.int64]] | None,
        cold: bool = False,
    ) -> tuple[Plan | None, HighsOutcome]:
        w = collect_weights(instance, o["objective"])
        inc = float(w[init.collects].sum()) if init is not None else 0.0
        lag = _lagrangian(instance, w, inc, min(
            LAGRANGIAN_SHARE * timer.remaining, LAGRANGIAN_MAX_S),
            NG_DIRECT_SHARE * timer.remaining)
        if lag.plan_value > inc + 1e-9:
            # a filled Lagrangian path beats the heuristics: start there
            init, inc = Plan(lag.plan), lag.plan_value
        if init is not None and meets(inc, lag.bound):
            # the warm start meets the Lagrangian bound: proven, no MILP
            out = HighsOutcome(
                Termination.OPTIMAL, SolutionStatus.OPTIMAL, None, inc,
                inc, timer.elapsed, {"bound_source": "lagrangian",
                                     "lagrangian_bound": round(lag.bound, 6),
                                     "lagrangian_iterations": lag.iterations,
                                     "ng_iterations": lag.ng_iterations})
            return init, out
        if split is not None and split[0] > 1:
            return self._by_components(instance, params, o, init, timer, w,
                                       lag, split, cold)
        b = build(instance, o["formulation"], o["objective"])
        build_s = timer.elapsed
        left = timer.remaining
        if left <= 0:
            left = 0.01
        if init is not None and (
                left < ROOT_S_PER_NONZERO * b.model.matrix().nnz):
            plan, out = _kicks_instead(instance, w, init, params, left, lag)
            out.details["build_s"] = round(build_s, 3)
            return plan, out
        warm = b.warm_start(init) if init is not None else None
        left = max(timer.remaining, 0.01)  # the warm start took time too
        out = run_frontend(frontend, b.model, params, left, warm)
        out.details["build_s"] = round(build_s, 3)
        out.details["lagrangian_bound"] = round(lag.bound, 6)
        out.details["lagrangian_iterations"] = lag.iterations
        out.details["ng_iterations"] = lag.ng_iterations
        plan = b.plan(out.values) if out.values is not None else None
        if plan is None and init is not None and warm is not None:
            # the backend found nothing better in time: keep the warm start
            plan = init
            out.status = SolutionStatus.FEASIBLE
        tb = trivial_bound(instance, o["objective"])
        if out.bound is None or not math.isfinite(out.bound) or (
                out.bound > tb):
            # HiGHS stopped before its root LP (its dual bound is then the
            # sum of all positive costs, 60428.8 on the engine-made
            # 1200-target day): the bound the target rows give (every
            # target at its best collect) is better and always valid.
            out.bound = tb
            out.details["bound_source"] = "targets"
        else:
            out.bound = float(out.bound)
            out.details["bound_source"] = "highs"
        if lag.bound < out.bound and out.termination != Termination.OPTIMAL:
            # valid for every plan (weak duality), tighter than HiGHS's
            out.bound = lag.bound
            out.details["bound_source"] = "lagrangian"
        if out.termination == Termination.INFEASIBLE:
            raise SolverError("MILP reported infeasible (model bug)")
        return plan, out

    def _by_components(
        self, instance: Instance, params: SolveParams, o: dict[str, Any],
        init: Plan | None, timer: Timer, w: NDArray[np.float64],
        lag: Multipliers,
        split: tuple[int, NDArray[np.int64], NDArray[np.int64]],
        cold: bool,
    ) -> tuple[Plan, HighsOutcome]:
        """One MILP per conflict component (:mod:`.components`); ``cold``:
        their first runs start without the warm start."""
        from .methods.components import solve_components

        n, label, pairs = split
        co = solve_components(
            instance, label, n, pairs, w, o["formulation"], o["objective"],
            init, params, timer,
            ROOT_S_PER_NONZERO + FEASIBILITY_JUMP_S_PER_NONZERO,
            cold_first=cold,
            # with no limit every component is solved to the end
            reserve=(TARGET_MOVE_SHARE * params.time_limit
                     if init is not None and math.isfinite(params.time_limit)
                     else 0.0))
        plan, bound, details = co.plan, co.bound, co.details
        if (co.termination == Termination.TIME_LIMIT and init is not None
                and timer.remaining > 2 * EXIT_S):
            # components too big for their root and feasibility jump in
            # the time left kept their warm-start parts, and the others
            # may have stopped short: the rest of the time goes to target
            # LNS on the components not proven, then kicks
            t0 = timer.elapsed
            plan, moved = _target_moves(instance, params, o, plan, timer,
                                        bound, co.open_targets)
            details["target_moves"] = moved
            details["target_moves_s"] = round(timer.elapsed - t0, 3)
            if timer.remaining > 2 * EXIT_S and not meets(
                    w[plan.collects].sum(), bound):
                plan, _ = _kicks_instead(instance, w, plan, params,
                                         timer.remaining, lag, bound,
                                         co.open_targets)
                details["kicks"] = True
        term, status = co.termination, co.status
        if lag.bound < bound and term != Termination.OPTIMAL:
            bound = lag.bound
            details["bound_source"] = "lagrangian"
        details["lagrangian_bound"] = round(lag.bound, 6)
        details["lagrangian_iterations"] = lag.iterations
        details["ng_iterations"] = lag.ng_iterations
        value = float(w[plan.collects].sum())
        if term != Termination.OPTIMAL and meets(value, bound):
            # the kicks met the bound (engine-made 1200-target day at
            # 1000 m, 60 s: the 476-target component skipped, its kicked
            # part at its trivial bound 476, the other one proven)
            term, status = Termination.OPTIMAL, SolutionStatus.OPTIMAL
        return plan, HighsOutcome(term, status, None, value, bound,
                                  timer.elapsed, details)


@register
class MilpCvxpySolver(MilpSolver):
    """The ``milp`` solver with the cvxpy front end by default."""

    name: ClassVar[str] = "milp-cvxpy"
    description: ClassVar[str] = (
        "the milp model through cvxpy (HiGHS backend), for cross-checks"
    )
    default_frontend: ClassVar[str] = "cvxpy"
    options: ClassVar[dict[str, Option]] = dict(MilpSolver.options)

    def available(self) -> bool:
        return importlib.util.find_spec("cvxpy") is not None


@register
class MilpFixingSolver(MilpSolver):
    """The ``milp`` solver with ``method="lagrangian-fixing"`` by default."""

    name: ClassVar[str] = "milp-fixing"
    description: ClassVar[str] = (
        "milp with Lagrangian variable fixing: multipliers, collects no "
        "better plan can use removed, exact MILP over the rest"
    )
    options: ClassVar[dict[str, Option]] = {
        **MilpSolver.options,
        "method": Option(
            str, "lagrangian-fixing", MilpSolver.options["method"].help,
            choices=METHODS),
    }
