"""Graph planners: longest paths in the transition DAG of collects.

Registered as ``graph``. Two ways to keep each target at most once:

* ``method="paper"`` -- the paper's planner (SatelliteTasking.jl
  ``solve_graph``): one label per collect, a predecessor is used only if its
  path does not hold the collect's target
  (:mod:`tasking_opt.solvers.paths.paper`). A heuristic, no bound.
* ``method="lagrangian"`` -- a multiplier per target on "at most once",
  subgradient steps, each iteration one longest path, repaired and
  gap-filled into a plan (:mod:`.lagrangian` picks the path, the shared
  loop of :mod:`tasking_opt.solvers.paths.lagrangian` runs the steps).
  Returns the best plan and a proven upper bound. The path is the
  target-aware no-return chain (``relaxation="no-return"``, the default
  with the own DP), the ng chain (``"ng"``) or any chain of the reduced DAG
  (``"plain"``, :mod:`.dag`, :mod:`.longest`).

Edge weights are the reward (``weights="nominal"``) or reward x p
(``"expected"``); the objective reported is the matching one.
``backend="networkx"`` runs the longest paths with
:func:`networkx.dag_longest_path` on the explicit reduced DAG instead of the
own compiled DP (same result, slower).
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np

from ...exceptions import SolverError
from ...instance import Instance
from ...plan import Plan
from ..base import (
    FLOOR_GRACE_S,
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
    target_best,
    trivial_bound,
)
from ..downlinks import schedule_downlinks
from ..heuristics.greedy import at_least_greedy, greedy_plan
from ..paths.colgen import exact_blocks, seeded_column_generation
from ..paths.paper import paper_longest_path, paper_path_in_time
from ..paths.values import PATH_S_PER_COLLECT
from .dag import ReducedDag, reduced_dag, to_networkx
from .lagrangian import (
    RELAXATIONS,
    LagrangianTrace,
    fill_gaps,
    lagrangian,
    relaxed_paths,
    repair,
)
from .longest import DagArrays, available_memory, longest_path, longest_path_nx
from .resources import fill_and_fly, plans_storage, resource_lagrangian

__all__ = [
    "DagArrays",
    "GraphSolver",
    "ReducedDag",
    "auto_relaxation",
    "check_memory",
    "collect_weights",
    "fill_gaps",
    "lagrangian",
    "longest_path",
    "longest_path_nx",
    "paper_longest_path",
    "reduced_dag",
    "repair",
    "to_networkx",
]


def _positive(v: float) -> bool:
    return v > 0


class _Greedy:
    """The day's ``probability`` greedy plan, made at most once (the
    Lagrangian's warm start and the floor of a cut run share it), until
    :data:`~..base.FLOOR_GRACE_S` past the limit at the latest."""

    def __init__(self, instance: Instance, timer: Timer) -> None:
        self.instance, self.timer = instance, timer
        self._plan: np.ndarray | None = None

    def __call__(self) -> np.ndarray:
        if self._plan is None:
            self._plan = greedy_plan(
                self.instance, "probability",
                deadline=self.timer.deadline(FLOOR_GRACE_S)).collects
        return self._plan


def check_memory(instance: Instance, relaxation: str,
                 avail: float | None) -> None:
    """Refuse, with a clear message, a day whose DP work arrays would not
    fit in ``avail`` bytes (None: unknown, no check), instead of being
    killed by the system part way.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> check_memory(chain_instance(3), "no-return", None)
    >>> try:
    ...     check_memory(chain_instance(3), "no-return", 10)
    ... except SolverError as e:
    ...     print(str(e).split(" needs")[0])
    graph: the longest-path DP over 3 collects
    """
    need = DagArrays.memory_estimate(instance.transitions, relaxation)
    if avail is not None and need > avail:
        raise SolverError(
            f"graph: the longest-path DP over "
            f"{instance.num_collects:,} collects needs about "
            f"{need / 1e9:.1f} GB, more than the "
            f"{avail / 1e9:.1f} GB available; use greedy, mdp or milp on "
            f"this instance")


def auto_relaxation(instance: Instance, backend: str, avail: float | None
                    ) -> tuple[str, str | None]:
    """The path relaxation of ``relaxation=auto``: no-return with the dp
    backend where its work arrays fit in ``avail`` bytes (None: unknown),
    else the plain path, whose arrays are a few per collect (its bound is
    weaker, its plans as feasible); and why no-return was not taken.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> auto_relaxation(chain_instance(3), "dp", None)
    ('no-return', None)
    >>> auto_relaxation(chain_instance(3), "dp", 500)[0]
    'plain'
    """
    if backend == "networkx":
        return "plain", None
    need = DagArrays.memory_estimate(instance.transitions, "no-return")
    if avail is None or need <= avail:
        return "no-return", None
    return "plain", (f"no-return needs about {need / 1e9:.1f} GB, "
                     f"{avail / 1e9:.1f} GB available")


@register
class GraphSolver(SolverBase):
    """Longest path in the transition DAG, paper-style or Lagrangian."""

    name = "graph"
    description = (
        "longest path in the reduced transition DAG; targets once per "
        "plan by the paper's visited check or a Lagrangian relaxation"
    )
    warm_up = True  # its clock stops its iterations: compile before it
    options = {
        # a path's value is a sum of collect weights; a backup's worth
        # depends on the scenarios its target already has, which no edge
        # weight can say
        "max_collects_per_target": Option(
            int, 1, "graph plans one collect per target (no backups: a "
            "backup's worth is not an edge weight; use milp, greedy "
            "rule=scenario, mdp or mcts)", choices=(1,)),
        "weights": Option(str, "expected", "edge weights: nominal | expected",
                          choices=("nominal", "expected")),
        "method": Option(str, "lagrangian", "paper | lagrangian",
                         choices=("paper", "lagrangian")),
        "iterations": Option(int, 200, "Lagrangian: max subgradient "
                             "iterations", check=lambda v: v >= 1,
                             check_msg="must be >= 1"),
        "step": Option(float, 1.0, "Lagrangian: initial Polyak factor "
                       "theta", check=lambda v: 0 < v <= 2,
                       check_msg="must be in (0, 2]"),
        "init": Option(str, "max", "Lagrangian: starting multipliers, "
                       "max (each target's best collect weight) | zero",
                       choices=("max", "zero")),
        "warm": Option(str, "auto", "Lagrangian: first plan, paper | "
                       "greedy | none | auto (the better of paper, if it "
                       "fits in max_memory, and greedy)",
                       choices=("auto", "paper", "greedy", "none")),
        "patience": Option(int, 3, "Lagrangian: iterations without a "
                           "better bound before theta is halved",
                           check=lambda v: v >= 1, check_msg="must be >= 1"),
        "backend": Option(str, "dp", "longest path: dp (own compiled DP) "
                          "| networkx", choices=("dp", "networkx")),
        "relaxation": Option(
            str, "auto", "Lagrangian path: no-return (target-aware, no "
            "return into the window just left; dp only) | ng (no return "
            "into any window still open: tighter, slower; dp only) | "
            "plain (any chain, the paper's DAG) | auto (no-return with "
            "dp where its arrays fit in memory, else plain; plain with "
            "networkx)", choices=("auto", *RELAXATIONS)),
        "dual": Option(
            str, "subgradient", "Lagrangian: subgradient | colgen (then "
            "column generation over the day's exact blocks in the time "
            "left, pricing by the relaxation's path, dp only: the master "
            "LP certifies how far the bound is from the relaxation's "
            "least one, details['dual'])",
            choices=("subgradient", "colgen")),
        "max_memory": Option(float, 2.0e9, "paper: bytes allowed for the "
                             "visited-target sets", check=_positive,
                             check_msg="must be > 0"),
    }

    def solve(self, instance: Instance, params: SolveParams) -> Result:
        timer = Timer(params.time_limit)
        o = params.options
        w = collect_weights(instance, o["weights"])
        details: dict[str, object] = {"method": o["method"],
                                      "weights": o["weights"],
                                      "backend": o["backend"]}
        greedy = _Greedy(instance, timer)
        # with storage rows the Lagrangian goes on over collects and
        # downlinks (.resources): the collect-only stage gets half the time
        storage = o["method"] == "lagrangian" and plans_storage(instance)
        stage = (timer.held_back(timer.limit / 2)
                 if storage and math.isfinite(timer.limit) else timer)
        keep: dict[str, np.ndarray] = {}
        if o["method"] == "paper":
            plan, bound, termination = _paper(instance, w, o, timer)
        else:
            plan, bound, termination = _lagrangian(instance, w, o, params,
                                                   stage, details, greedy,
                                                   keep)
        if termination is Termination.TIME_LIMIT:
            # a stage cut short may hold less than the cheap greedy plan
            plan, used = at_least_greedy(instance, plan, w, greedy())
            details["greedy_floor"] = used
        if storage:
            return _with_storage(instance, w, o, params, timer, details,
                                 plan, bound, termination, keep.get("lam"))
        if instance.onboard is not None:
            details["resources"] = "schedule_downlinks"
        status = SolutionStatus.FEASIBLE
        if bound is not None and float(w[plan].sum()) >= bound - 1e-9 * max(
                1.0, abs(bound)):
            status, termination = SolutionStatus.OPTIMAL, Termination.OPTIMAL
        return make_result(
            self.name, instance, Plan(plan),
            objective_kind=o["weights"], termination=termination,
            status=status, bound=bound, runtime=timer.elapsed,
            params=params, solver_version=f"networkx {nx.__version__}",
            details=details,
        )


def _paper(
    instance: Instance, w: np.ndarray, o: dict,  # type: ignore[type-arg]
    timer: Timer,
) -> tuple[np.ndarray, None, Termination]:
    """The paper's planner: its path, and whether the clock cut it."""
    _, path, finished = paper_path_in_time(instance, w, timer,
                                           o["max_memory"])
    return (np.asarray(path, dtype=np.int64), None,
            Termination.HEURISTIC if finished else Termination.TIME_LIMIT)


def _lagrangian(
    instance: Instance, w: np.ndarray, o: dict,  # type: ignore[type-arg]
    params: SolveParams, timer: Timer, details: dict[str, object],
    greedy: _Greedy, keep: dict[str, np.ndarray] | None = None,
) -> tuple[np.ndarray, float, Termination]:
    """The Lagrangian method: best plan, bound and why it stopped (and,
    in ``keep["lam"]``, the target multipliers of the best bound).

    A run whose clock expires before the first path (or that has too
    little time left to build the paths and run one,
    :data:`~..paths.values.PATH_S_PER_COLLECT`) keeps the trivial bound
    (every target at its best collect), which always holds.
    """
    relaxation = o["relaxation"]
    avail = available_memory()
    if relaxation == "auto":
        relaxation, why = auto_relaxation(instance, o["backend"], avail)
        if why is not None:
            details["relaxation_reason"] = why
    if relaxation != "plain" and o["backend"] == "networkx":
        raise SolverError(
            f"graph: relaxation {relaxation!r} needs backend 'dp' "
            "(networkx runs the plain longest path)")
    details["relaxation"] = relaxation
    check_memory(instance, relaxation, avail)
    init = _warm_plan(instance, w, o, params, details, timer, greedy)
    if math.isfinite(timer.limit) and (
            timer.remaining < PATH_S_PER_COLLECT * instance.num_collects):
        details.update(iterations=0, stopped="time_limit")
        plan = init if init is not None else np.zeros(0, dtype=np.int64)
        return plan, trivial_bound(instance, o["weights"]), \
            Termination.TIME_LIMIT
    lam0 = None
    if o["init"] == "max":
        lam0 = target_best(instance.collects.target, w, instance.num_targets)
    path_solver = None
    if o["backend"] == "networkx":
        dag = reduced_dag(instance.transitions)
        details["dag_edges"] = dag.num_edges

        def path_solver(x: np.ndarray) -> tuple[float, list[int]]:
            return longest_path_nx(instance.transitions, x, dag)

    plan, _, ub, trace = lagrangian(
        instance, w, iterations=o["iterations"], step=o["step"],
        patience=o["patience"], gap=params.gap, timer=timer,
        path_solver=path_solver, initial=init, multipliers=lam0,
        relaxation=relaxation,
    )
    # the subgradient stops at its iteration budget or because its bound
    # stopped improving (stalled, zero subgradient, vanishing step): say
    # which, so a user knows whether more iterations could help
    termination = {
        "gap": Termination.GAP,
        "time_limit": Termination.TIME_LIMIT,
        "iterations": Termination.ITERATION_LIMIT,
    }.get(trace.stopped, Termination.CONVERGED)
    details.update(iterations=trace.iterations, lower=trace.lower,
                   upper=trace.upper, stopped=trace.stopped)
    if keep is not None and trace.multipliers is not None:
        keep["lam"] = trace.multipliers
    if not math.isfinite(ub):
        ub = trivial_bound(instance, o["weights"])
    if o["dual"] == "colgen" and not timer.expired():
        ub, termination = _column_generation(
            instance, w, relaxation, trace, plan, ub, termination, timer,
            details)
    return plan, ub, termination


def _column_generation(
    instance: Instance, w: np.ndarray, relaxation: str,
    trace: LagrangianTrace, plan: np.ndarray, ub: float,
    termination: Termination, timer: Timer, details: dict[str, object],
) -> tuple[float, Termination]:
    """Column generation from the subgradient's best multipliers
    (:func:`~..paths.colgen.column_generation`): the lower bound of the
    two, and the dual's certificate in ``details["dual"]``."""
    if relaxation == "plain":
        raise SolverError("graph: dual 'colgen' prices by the no-return or "
                          "ng path (relaxation plain has no exact DP value "
                          "here)")
    tgt = instance.collects.target.astype(np.int64)
    nt = instance.num_targets
    lam0 = (trace.multipliers if trace.multipliers is not None
            else target_best(tgt, w, nt))
    start = ub
    blocks = exact_blocks(instance)
    cert, seeded = seeded_column_generation(
        relaxed_paths(instance, relaxation), w, tgt, nt, blocks, lam0,
        np.asarray(plan, dtype=np.int64), timer.remaining)
    details["dual"] = {
        "method": "colgen", "blocks": int(blocks.max()) + 1 if blocks.size
        else 0, "lp": round(cert.lp, 6), "bound": round(cert.bound, 6),
        "converged": cert.converged, "iterations": cert.iterations,
        "seed_iterations": seeded, "columns": cert.columns}
    ub = min(ub, cert.bound)
    if ub < start:
        details["bound_source"] = "column generation"
    if cert.converged and termination != Termination.GAP:
        termination = Termination.CONVERGED
    elif timer.expired():
        termination = Termination.TIME_LIMIT
    return ub, termination


def _with_storage(
    instance: Instance, w: np.ndarray, o: dict,  # type: ignore[type-arg]
    params: SolveParams, timer: Timer, details: dict[str, object],
    plan: np.ndarray, bound: float, termination: Termination,
    lam: np.ndarray | None,
) -> Result:
    """The resource stage (:mod:`.resources`): from the collect-only
    plan flown by ``schedule_downlinks`` and the collect-only stage's
    target multipliers, subgradient steps on the target, storage and
    level multipliers; the best flyable plan, its downlinks planned here,
    and the smaller of the two bounds."""
    from ...evaluate import is_feasible

    warm = schedule_downlinks(instance, Plan(plan))
    if not is_feasible(warm, instance):  # pragma: no cover - a repair bug
        warm = Plan(np.zeros(0, dtype=np.int64))
    warm_value = float(w[warm.collects].sum())
    run = resource_lagrangian(
        instance, w, initial=warm, multipliers=lam,
        iterations=o["iterations"], step=o["step"], patience=o["patience"],
        gap=params.gap, timer=timer)
    best, value, source = run.plan, run.plan_value, run.source
    if not timer.expired():
        filled = fill_and_fly(instance, best, w)
        if filled is not None and float(w[filled.collects].sum()) > value:
            best, value, source = filled, float(w[filled.collects].sum()), \
                "filled"
    ub = min(bound, run.bound)
    details["resources"] = {
        "method": "lagrangian over storage rows",
        "iterations": run.iterations, "stopped": run.stopped,
        "bound": run.bound, "collect_bound": bound,
        "repaired_value": warm_value, "value": value, "plan_from": source,
        "battery": "left to schedule_downlinks (not in the bound)",
        "lower": run.lower, "upper": run.upper,
    }
    details["downlinks"] = {
        "scheduled": int(best.downlinks.size),
        "collects_dropped": max(0, int(len(plan) - len(best)))}
    if run.stopped == "time_limit":
        termination = Termination.TIME_LIMIT
    status = SolutionStatus.FEASIBLE
    if value >= ub - 1e-9 * max(1.0, abs(ub)):
        status, termination = SolutionStatus.OPTIMAL, Termination.OPTIMAL
    return make_result(
        "graph", instance, best, objective_kind=o["weights"],
        termination=termination, status=status, bound=ub,
        runtime=timer.elapsed, params=params,
        solver_version=f"networkx {nx.__version__}", details=details,
        resources_planned=True)


def _warm_plan(
    instance: Instance,
    w: np.ndarray,
    o: dict,  # type: ignore[type-arg]
    params: SolveParams,
    details: dict[str, object],
    timer: Timer,
    greedy: _Greedy,
) -> np.ndarray | None:
    """The best of the caller's plan and the requested heuristic plan
    (the paper's plan only if it finishes within the time limit)."""
    from ...evaluate import is_feasible

    plans = []
    if params.initial_plan is not None and is_feasible(
            params.initial_plan, instance):
        plans.append(params.initial_plan.collects)
    warm = o["warm"]
    use = {"paper", "greedy"} if warm == "auto" else {warm} - {"none"}
    if warm == "auto":
        nt, n = instance.num_targets, instance.num_collects
        if n * ((nt + 7) // 8) + n * nt > o["max_memory"]:
            use.discard("paper")
    # greedy first: it is cheap, and the paper's walk may not finish
    greedy_warm = greedy() if "greedy" in use else None
    named = []
    if "paper" in use:
        _, path, finished = paper_path_in_time(instance, w, timer,
                                               o["max_memory"])
        if finished:
            named.append(("paper", np.asarray(path, np.int64)))
        else:
            details["paper_cut"] = True
    if greedy_warm is not None:
        named.append(("greedy", greedy_warm))
    plans += [p for _, p in named]
    if not plans:
        details["warm"] = "none"
        return None
    best = max(plans, key=lambda p: float(w[p].sum()))
    details["warm"] = next((k for k, p in named if p is best), "initial_plan")
    return best
