"""Lagrangian relaxation of "each target at most once" on the DAG.

The problem is a longest path in the transition DAG with the side
constraints ``sum_{c of target t} x_c <= 1``. Relaxing them with
multipliers ``lambda_t >= 0`` gives

    L(lambda) = max over paths of sum_c (w_c - lambda_{t(c)}) x_c
                + sum_t lambda_t  >=  optimum,

one longest path per evaluation. Three relaxations of the path:

* ``"plain"`` -- any chain of collects (the paper's DAG). A collect whose
  modified weight is negative is never worth taking: skipping a collect
  keeps a chain feasible (the relation is transitive), so the weights are
  clipped at 0 without changing ``L``, and the path stays a networkx
  longest path;
* ``"no-return"`` (default) -- the target-aware chain of
  :func:`~tasking_opt.solvers.paths.chains.longest_chain_no_return`: no entry
  into a window of the collect's own target, and no return into the
  window just left (X, Y, X in one pass). No feasible plan does either,
  so ``L`` is still an upper bound, and a much lower one (synthetic
  5,000-target day: 3786.6 against 4975.6 for the plain path). Weights
  are not clipped there (dropping a negative collect can make a return).

The multipliers follow the subgradient ``g_t = 1 - (times t is on the
path)`` with Polyak's step ``theta (L - LB) / ||g||^2`` (``theta`` halved
after ``patience`` iterations without a better bound). Every iteration's
path is repaired into a plan by keeping, for each target, its best collect
(dropping collects keeps feasibility by transitivity), then a greedy pass
inserts collects of untaken targets into the gaps. The best plan and the
lowest ``L`` are kept, so the gap between them is proven.

Starting from ``lambda_t = max_c w_c`` over the target's collects makes the
first bound the trivial one (every target at its best collect, agility
ignored) and every later one at least as good. The dual is degenerate when
several collects of a target share its best weight (p = 1 in the middle of
a window), so the bound improves slowly from there; a warm-start plan
(the paper's planner or greedy) gives Polyak's step a good target.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ...instance import Instance
from ..base import Timer
from ..heuristics.local_search import fill_gaps
from ..paths.chains import ChainStructure, longest_chain_no_return, repair
from ..paths.ngchains import NgChains
from .longest import DagArrays, longest_path

PathSolver = Callable[[NDArray[np.float64]], tuple[float, list[int]]]

__all__ = [
    "RELAXATIONS", "LagrangianTrace", "fill_gaps", "lagrangian",
    "no_return_paths", "repair",
]

RELAXATIONS = ("no-return", "plain", "ng")
# stop once this many times ``patience`` iterations in a row gave no
# better bound (theta has then been halved that often: converged)
STALL_STOP = 5


def no_return_paths(instance: Instance) -> PathSolver:
    """Longest target-aware no-return chains for any collect weights.

    The structure (entries into a window of the collect's own target
    dropped) is built once, by one compiled filter: 2.0 s and 1.6 GB on the
    engine's 16,868-target day (403 M entries).
    """
    c = instance.collects
    cs = ChainStructure.from_transitions(instance.transitions, c.start,
                                         c.target)

    def path_solver(x: NDArray[np.float64]) -> tuple[float, list[int]]:
        val, path = longest_chain_no_return(cs, x)
        return val, path.tolist()

    return path_solver


@dataclass
class LagrangianTrace:
    """What the subgradient loop did."""

    iterations: int = 0
    lower: list[float] = field(default_factory=list)
    upper: list[float] = field(default_factory=list)
    stopped: str = "iterations"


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

    Parameters
    ----------
    instance
        The instance.
    weights
        ``(n,)`` collect weights (>= 0).
    iterations
        Maximum number of longest-path solves.
    step
        Initial Polyak factor ``theta`` (0 < theta <= 2 is the classic
        range).
    patience
        Iterations without a better bound before ``theta`` is halved.
    gap
        Stop once ``(UB - LB) / UB <= gap``.
    timer
        Stop when it expires.
    path_solver
        Longest plain path ``weights -> (value, path)`` (weights clipped at
        0); default the own DP (:func:`~.longest.longest_path`). Given, it
        is the relaxation.
    initial
        A feasible plan to start the lower bound from.
    multipliers
        ``(num_targets,)`` starting multipliers (default 0).
    relaxation
        ``"no-return"``, ``"ng"`` or ``"plain"`` (see the module text),
        when no ``path_solver`` is given. The loop also ends after
        :data:`STALL_STOP` x ``patience`` iterations without a better
        bound.

    Returns
    -------
    plan, lower, upper, trace
        Best plan, its weight, the best (lowest) dual bound and the log.
    """
    c = instance.collects
    tgt = c.target.astype(np.int64)
    nt = instance.num_targets
    w0 = np.asarray(weights, dtype=float)
    if relaxation not in RELAXATIONS:
        raise ValueError(f"relaxation must be one of {RELAXATIONS}, "
                         f"got {relaxation!r}")
    clip = path_solver is not None or relaxation == "plain"
    if path_solver is None and relaxation == "plain":
        arrays = DagArrays(instance.transitions, c.start)

        def path_solver(x: NDArray[np.float64]) -> tuple[float, list[int]]:
            return longest_path(arrays, x)
    elif path_solver is None and relaxation == "ng":
        ng = NgChains.of_instance(instance)

        def path_solver(x: NDArray[np.float64]) -> tuple[float, list[int]]:
            val, path = ng.best_path(x)
            return val, path.tolist()
    elif path_solver is None:
        path_solver = no_return_paths(instance)
    timer = timer or Timer()
    lam = (np.zeros(nt) if multipliers is None
           else np.array(multipliers, dtype=float))
    best_plan = (
        np.zeros(0, dtype=np.int64) if initial is None
        else np.asarray(initial, dtype=np.int64)
    )
    lb = float(w0[best_plan].sum()) if best_plan.size else 0.0
    ub = math.inf
    theta = step
    stall = since_gain = 0
    trace = LagrangianTrace()
    for it in range(iterations):
        if timer.expired():
            trace.stopped = "time_limit"
            break
        wl = w0 - lam[tgt]
        if clip:
            wl = np.maximum(wl, 0.0)
        val, path = path_solver(wl)
        bound = val + float(lam.sum())
        trace.iterations = it + 1
        if bound < ub - 1e-12:
            ub, stall, since_gain = bound, 0, 0
        else:
            stall += 1
            since_gain += 1
            if stall >= patience:
                theta, stall = theta / 2, 0
        plan = repair(path, tgt, w0)
        value = float(w0[plan].sum())
        # filling gaps costs several longest paths; only try it on repaired
        # paths that come close to the best plan
        if value > lb - 0.05 * abs(lb):
            plan = fill_gaps(instance, plan, w0)
            value = float(w0[plan].sum())
        if value > lb:
            lb, best_plan = value, plan
        trace.lower.append(lb)
        trace.upper.append(ub)
        if ub <= 0 or (ub - lb) <= gap * abs(ub):
            trace.stopped = "gap"
            break
        if since_gain >= STALL_STOP * patience:
            trace.stopped = "converged"
            break
        counts = np.bincount(tgt[path], minlength=nt) if path else (
            np.zeros(nt, dtype=np.int64))
        g = 1.0 - counts
        # multipliers at 0 with g > 0 cannot move: leave them out of the norm
        g[(lam <= 0) & (g > 0)] = 0.0
        norm = float(g @ g)
        if norm == 0:
            # the path is feasible and the multipliers complementary: no
            # subgradient direction is left
            trace.stopped = "stationary"
            break
        s = theta * (bound - lb) / norm
        lam = np.maximum(lam - s * g, 0.0)
    return best_plan, lb, ub, trace
