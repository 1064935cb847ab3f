"""The graph solver's Lagrangian method: its relaxations of the path.

The problem is a longest path in the transition DAG with the side
constraints ``sum_{c of target t} x_c <= 1``. Relaxing them with
multipliers ``lambda_t >= 0`` gives

    L(lambda) = max over paths of sum_c (w_c - lambda_{t(c)}) x_c
                + sum_t lambda_t  >=  optimum,

one longest path per evaluation, minimised by the shared subgradient loop
:func:`~tasking_opt.solvers.paths.lagrangian.run_subgradient`. This module
picks the path (the relaxation):

* ``"plain"`` -- any chain of collects (the paper's DAG). A collect whose
  modified weight is negative is never worth taking: skipping a collect
  keeps a chain feasible (the relation is transitive), so the weights are
  clipped at 0 without changing ``L``, and the path stays a networkx
  longest path;
* ``"no-return"`` (default) -- the target-aware chain of
  :func:`~tasking_opt.solvers.paths.chains.longest_chain_no_return`: no entry
  into a window of the collect's own target, and no return into the
  window just left (X, Y, X in one pass). No feasible plan does either,
  so ``L`` is still an upper bound, and a much lower one than the plain
  path's. Weights are not clipped there (dropping a negative collect can
  make a return);
* ``"ng"`` -- chains that remember every window still open
  (:class:`~tasking_opt.solvers.paths.ngchains.NgChains`): tighter, slower.

Starting from ``lambda_t = max_c w_c`` over the target's collects makes the
first bound the trivial one (every target at its best collect, agility
ignored) and every later one at least as good. The dual is degenerate when
several collects of a target share its best weight (p = 1 in the middle of
a window), so the bound improves slowly from there; a warm-start plan
(the paper's planner or greedy) gives Polyak's step a good target.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ...instance import Instance
from ..base import Timer
from ..heuristics.local_search import fill_gaps
from ..paths.chains import ChainStructure, longest_chain_no_return, repair
from ..paths.lagrangian import StepRule, run_subgradient
from ..paths.ngchains import NgChains
from .longest import DagArrays, longest_path

PathSolver = Callable[[NDArray[np.float64]], tuple[float, list[int]]]

__all__ = [
    "RELAXATIONS", "LagrangianTrace", "PathSolver", "fill_gaps", "lagrangian",
    "no_return_paths", "relaxed_paths", "repair",
]

RELAXATIONS = ("no-return", "plain", "ng")


def no_return_paths(instance: Instance) -> PathSolver:
    """Longest target-aware no-return chains for any collect weights.

    The structure (entries into a window of the collect's own target
    dropped) is built once, by one compiled filter.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> no_return_paths(chain_instance(3))(np.ones(3))
    (3.0, [0, 1, 2])
    """
    c = instance.collects
    cs = ChainStructure.from_transitions(instance.transitions,
                                         instance.chain_start, c.target)

    def path_solver(x: NDArray[np.float64]) -> tuple[float, list[int]]:
        val, path = longest_chain_no_return(cs, x)
        return val, path.tolist()

    return path_solver


def _check(relaxation: str) -> None:
    if relaxation not in RELAXATIONS:
        raise ValueError(f"relaxation must be one of {RELAXATIONS}, "
                         f"got {relaxation!r}")


def _clipped(path_solver: PathSolver) -> PathSolver:
    """The plain path for weights clipped at 0 (the clip keeps ``L``)."""

    def clipped(x: NDArray[np.float64]) -> tuple[float, list[int]]:
        return path_solver(np.maximum(x, 0.0))

    return clipped


def relaxed_paths(instance: Instance, relaxation: str) -> PathSolver:
    """The longest path of a relaxation (:data:`RELAXATIONS`).

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> relaxed_paths(chain_instance(3), "plain")(np.array([1.0, -1.0, 1.0]))
    (2.0, [0, 2])
    """
    _check(relaxation)
    if relaxation == "plain":
        arrays = DagArrays(instance.transitions, instance.chain_start)

        def plain(x: NDArray[np.float64]) -> tuple[float, list[int]]:
            return longest_path(arrays, x)

        return _clipped(plain)
    if relaxation == "ng":
        ng = NgChains.of_instance(instance)

        def ng_path(x: NDArray[np.float64]) -> tuple[float, list[int]]:
            val, path = ng.best_path(x)
            return val, path.tolist()

        return ng_path
    return no_return_paths(instance)


@dataclass
class LagrangianTrace:
    """What the subgradient loop did."""

    iterations: int = 0
    lower: list[float] = field(default_factory=list)
    upper: list[float] = field(default_factory=list)
    stopped: str = "iterations"
    #: the target multipliers of the best bound (None before any step)
    multipliers: NDArray[np.float64] | None = None


def lagrangian(
    instance: Instance,
    weights: NDArray[np.float64],
    *,
    iterations: int = 50,
    step: float = 2.0,
    patience: int = 5,
    gap: float = 1e-4,
    timer: Timer | None = None,
    path_solver: PathSolver | None = None,
    initial: NDArray[np.int64] | None = None,
    multipliers: NDArray[np.float64] | None = None,
    relaxation: str = "no-return",
) -> tuple[NDArray[np.int64], float, float, LagrangianTrace]:
    """Subgradient optimisation of the Lagrangian dual with plan repair.

    Every step's path is repaired into a plan (each target's best collect)
    and, when near the best plan, gap-filled with collects of untaken
    targets; the best plan and the lowest ``L`` are kept, so the gap
    between them is proven.

    Parameters
    ----------
    instance
        The instance.
    weights
        ``(n,)`` collect weights (>= 0).
    iterations
        Maximum number of longest-path solves.
    step
        Initial Polyak factor ``theta`` (classically in (0, 2]).
    patience
        Iterations without a better bound before ``theta`` is halved; the
        loop ends after
        :data:`~tasking_opt.solvers.paths.lagrangian.STALL_STOP` x
        ``patience`` iterations without one.
    gap
        Stop once ``(UB - LB) / UB <= gap``.
    timer
        Stop when it expires (checked before each path).
    path_solver
        Longest plain path ``weights -> (value, path)``, run on weights
        clipped at 0; given, it is the relaxation.
    initial
        A feasible plan to start the lower bound from.
    multipliers
        ``(num_targets,)`` starting multipliers (default 0).
    relaxation
        ``"no-return"``, ``"ng"`` or ``"plain"`` (see the module text),
        when no ``path_solver`` is given.

    Returns
    -------
    plan, lower, upper, trace
        Best plan, its weight, the best (lowest) dual bound and the log.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> plan, lb, ub, trace = lagrangian(chain_instance(3), np.ones(3))
    >>> plan.tolist(), lb, ub, trace.stopped
    ([0, 1, 2], 3.0, 3.0, 'gap')
    """
    _check(relaxation)
    paths = (relaxed_paths(instance, relaxation) if path_solver is None
             else _clipped(path_solver))
    w0, nt = np.asarray(weights, dtype=float), instance.num_targets
    plan0 = np.asarray([] if initial is None else initial, dtype=np.int64)
    lb0 = float(w0[plan0].sum()) if plan0.size else 0.0
    rule = StepRule(theta=step, patience=patience, gap=gap, gap_floor=0.0,
                    relative_gain=False, stall_first=False, time_first=True)
    run = run_subgradient(
        paths, w0, instance.collects.target.astype(np.int64), nt,
        np.zeros(nt) if multipliers is None else multipliers,
        rule=rule, iterations=iterations, timer=timer or Timer(),
        lower=lb0, plan0=plan0, plan_value0=lb0, fill=instance, record=True,
        deadline=None if timer is None else timer.deadline(),
    )
    trace = LagrangianTrace(run.solves, run.lower, run.upper, run.stopped,
                            run.lam)
    return run.plan, run.plan_value, run.bound, trace
