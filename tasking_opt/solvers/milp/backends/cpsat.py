"""The CP-SAT back end: the same sparse model, solved by OR-Tools CP-SAT.

CP-SAT is a constraint-programming solver over integers with clause
learning, an LP relaxation with cuts, and a portfolio of search workers
(LNS, feasibility jump, core-based search) run side by side. On the dense
small days of the toolkit (1,000-2,000 collects in half an hour, every
window overlapping many others) it proves optima that HiGHS's branch and
bound does not reach in minutes; on the big engine-made days HiGHS is
better (docs/benchmarks.md).

:func:`solve_cpsat` reads a :class:`~..formulations.model.LinearModel` and
writes the CP-SAT model protocol buffer directly (no Python object per
variable). Three translations make it exact:

* every column becomes an integer variable over its bounds. The continuous
  columns of the formulations (flow arcs, scenario captures) take integral
  values in an optimal solution once the collects are integral (a plan is
  one path; a capture is 0 or 1), so nothing is lost;
* rows of 0/1 columns with unit coefficients and right-hand side 1 (the
  target and clique rows) become ``at_most_one`` constraints, which CP-SAT
  propagates as cliques; other rows stay linear;
* CP-SAT needs integer objective coefficients: where a small integer
  multiple of every cost is integral (integer rewards, p a multiple of
  1/K) that multiple is the objective, exactly; else the costs are scaled
  by :data:`COST_RESOLUTION` over the largest one and rounded. The objective
  reported is the true (float) value of the returned vector, and the
  bound is CP-SAT's scaled bound plus the largest gain the rounding can
  hide, so it stays a valid bound of the unscaled problem.
"""

from __future__ import annotations

import atexit
import math
import threading
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ....exceptions import SolverError
from ...base import SolutionStatus, Termination
from ..formulations.model import LinearModel
from .highs import WAIT_S, HighsOutcome

__all__ = [
    "COST_RESOLUTION", "DEFAULT_WORKERS", "MAX_EXACT_VALUES",
    "MAX_MULTIPLIER", "CpsatModel", "cpsat_available", "cpsat_version",
    "exact_multiplier", "solve_cpsat", "to_cpsat",
]

#: The largest cost becomes this integer: with about 60 collects in a plan
#: the rounding moves a plan's value by at most ~2e-6 of one collect's
#: weight, far below the gaps that matter.
COST_RESOLUTION = 2**24
#: Exact integer costs are looked for among multipliers up to this, on
#: at most this many distinct cost values.
MAX_MULTIPLIER = 10_000
MAX_EXACT_VALUES = 20_000
#: Seconds kept back from CP-SAT's own time limit for the caller to read
#: the answer (CP-SAT stops within a few milliseconds of its limit).
CPSAT_EXIT_S = 0.05
#: Search workers where the caller names no thread count: CP-SAT's full
#: portfolio (LNS, feasibility jump, core search, LP) needs about eight;
#: on two cores eight workers proved a dense 60-target day in 10 s where
#: two took 37 s (they time-share the cores).
DEFAULT_WORKERS = 8
#: Relative tolerance under which a CP-SAT optimum counts as closed on the
#: unscaled objective.
CLOSED_TOL = 1e-6


def cpsat_available() -> bool:
    """Whether OR-Tools (its CP-SAT solver) is installed."""
    import importlib.util

    return importlib.util.find_spec("ortools") is not None


def cpsat_version() -> str:
    """``"OR-Tools CP-SAT x.y.z"`` of the installed ortools."""
    import ortools

    return f"OR-Tools CP-SAT {ortools.__version__}"


class CpsatModel:
    """A :class:`LinearModel` written as a CP-SAT model.

    Attributes
    ----------
    model
        The ``cp_model.CpModel``.
    scale
        Cost multiplier (the integer costs are ``round(scale * c)``).
    slack
        Most the unscaled objective of any feasible vector can exceed its
        scaled objective divided by ``scale``.
    at_most_one, linear
        How many rows became ``at_most_one`` and linear constraints.
    """

    def __init__(self, model: Any, scale: float, slack: float,
                 at_most_one: int, linear: int) -> None:
        self.model = model
        self.scale = scale
        self.slack = slack
        self.at_most_one = at_most_one
        self.linear = linear


def _integral(name: str, values: NDArray[np.float64]) -> None:
    if values.size and not np.array_equal(values, np.round(values)):
        raise SolverError(
            f"CP-SAT needs integral {name}; this model has fractional ones")


def _column_bounds(model: LinearModel) -> tuple[NDArray, NDArray]:
    lo = np.ceil(model.col_lower - 1e-9)
    hi = np.floor(model.col_upper + 1e-9)
    if not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        raise SolverError("CP-SAT needs finite bounds on every column")
    if (lo > hi).any():
        raise SolverError("a column's bounds admit no integer value")
    return lo.astype(np.int64), hi.astype(np.int64)


def exact_multiplier(c: NDArray[np.float64]) -> int | None:
    """The least integer ``m`` that makes every cost ``m * c`` integral,
    or None (no such ``m`` up to :data:`MAX_MULTIPLIER`, or one that would
    make a cost above :data:`COST_RESOLUTION`).

    Rewards are often integers and p a multiple of 1/K, so reward x p is
    a multiple of 1/K: small exact integer costs suit CP-SAT's objective
    reasoning far better than rounded ones.

    Examples
    --------
    >>> exact_multiplier(np.array([2.0, 0.5, 3.7]))
    10
    >>> exact_multiplier(np.array([np.pi])) is None
    True
    """
    u = np.unique(np.abs(c[c != 0]))
    if u.size == 0:
        return 1
    if u.size > MAX_EXACT_VALUES:
        return None
    top = float(u[-1])
    for m in range(1, MAX_MULTIPLIER + 1):
        if m * top > COST_RESOLUTION:
            return None
        v = u * m
        if np.abs(v - np.round(v)).max() <= 1e-9 * max(1.0, m * top):
            return m
    return None


def _costs(c: NDArray[np.float64], lo: NDArray, hi: NDArray,
           ) -> tuple[NDArray[np.int64], float, float]:
    """Integer costs, their scale and the slack of the rounding (0 where
    an exact multiplier exists)."""
    top = float(np.abs(c).max()) if c.size else 0.0
    if top == 0.0:
        return np.zeros(c.shape[0], dtype=np.int64), 1.0, 0.0
    m = exact_multiplier(c)
    if m is not None:
        return np.round(c * m).astype(np.int64), float(m), 0.0
    scale = COST_RESOLUTION / top
    a = np.round(c * scale)
    err = c - a / scale  # unscaled minus scaled, per unit of the column
    # most the true objective can exceed the scaled one over the box
    slack = float(np.maximum(err * hi, err * lo).sum())
    return a.astype(np.int64), scale, max(slack, 0.0)


def to_cpsat(model: LinearModel) -> CpsatModel:
    """Write ``model`` (maximise) as a CP-SAT model.

    Raises
    ------
    SolverError
        Fractional matrix coefficients, infinite column bounds, or bounds
        with no integer between them.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import random_instance
    >>> from tasking_opt.solvers.milp.formulations.build import build
    >>> inst, _ = random_instance(6, horizon=900, seed=1)
    >>> cm = to_cpsat(build(inst, "clique", "nominal").model)
    >>> cm.at_most_one, cm.linear     # target and clique rows
    (135, 0)
    >>> cm = to_cpsat(build(inst, "flow", "nominal").model)
    >>> cm.at_most_one, cm.linear     # target rows; flow balance rows
    (6, 608)
    """
    from ortools.sat.python import cp_model

    a = model.matrix().tocsr()
    _integral("matrix coefficients", a.data)
    lo, hi = _column_bounds(model)
    cost, scale, slack = _costs(model.objective(), lo, hi)
    cm = cp_model.CpModel()
    proto = cm.proto
    for j in range(model.num_cols):
        proto.variables.add().domain.extend([int(lo[j]), int(hi[j])])
    # activity range of every row, to drop redundant sides
    pos = a.multiply(a > 0)
    neg = a.multiply(a < 0)
    amin = pos @ lo + neg @ hi
    amax = pos @ hi + neg @ lo
    rlo = np.maximum(np.ceil(model.row_lower - 1e-9), amin)
    rhi = np.minimum(np.floor(model.row_upper + 1e-9), amax)
    # rows of 0/1 columns with unit coefficients, one nonzero pass
    ptr, ind, dat = a.indptr, a.indices, a.data
    length = np.diff(ptr)
    row_of = np.repeat(np.arange(model.num_rows), length)
    unit_entry = (dat == 1) & (lo[ind] == 0) & (hi[ind] == 1)
    unit = np.bincount(row_of, weights=unit_entry,
                       minlength=model.num_rows) == length
    empty = np.flatnonzero(rlo > rhi)
    if empty.size:
        raise SolverError(f"row {int(empty[0])} of the model admits no value")
    # a row whose activity range lies inside its sides always holds
    live = np.flatnonzero((rlo > amin) | (rhi < amax))
    clique = unit & (rhi == 1) & (rlo <= amin)
    ones, lin = 0, 0
    for i in live:
        cols = ind[ptr[i]:ptr[i + 1]]
        ct = proto.constraints.add()
        if clique[i]:
            ct.at_most_one.literals.extend(cols.tolist())
            ones += 1
        else:
            ct.linear.vars.extend(cols.tolist())
            ct.linear.coeffs.extend(
                dat[ptr[i]:ptr[i + 1]].astype(np.int64).tolist())
            ct.linear.domain.extend([int(rlo[i]), int(rhi[i])])
            lin += 1
    used = np.flatnonzero(cost)
    # CP-SAT minimises: the maximisation is -(-a x), reported back as a x
    proto.objective.vars.extend(used.tolist())
    proto.objective.coeffs.extend((-cost[used]).tolist())
    proto.objective.scaling_factor = -1.0
    return CpsatModel(cm, scale, slack, ones, lin)


def _set_parameters(solver: Any, time_limit: float, gap: float,
                    threads: int | None, seed: int, verbose: bool) -> None:
    p = solver.parameters
    if math.isfinite(time_limit):
        p.max_time_in_seconds = max(time_limit - CPSAT_EXIT_S, 0.01)
    p.relative_gap_limit = float(gap)
    p.random_seed = int(seed)
    p.num_workers = int(threads) if threads is not None else DEFAULT_WORKERS
    p.log_search_progress = bool(verbose)
    # Ctrl-C stays Python's: the waiting thread stops the search
    p.catch_sigint_signal = False


#: CP-SAT runs still going on their threads, with the event each sets when
#: it ends: stopped at interpreter exit (a search thread still inside
#: CP-SAT at exit aborts the process). An event, not ``Thread.join``: a
#: join interrupted by Ctrl-C can mark a running thread as ended.
_RUNNING: dict[threading.Event, Any] = {}
_RUNNING_LOCK = threading.Lock()
#: Seconds to wait for a stopped search to end (Ctrl-C, exit).
STOP_WAIT_S = 10.0


@atexit.register
def _stop_running() -> None:
    with _RUNNING_LOCK:
        running = list(_RUNNING.items())
    for done, solver in running:
        solver.stop_search()
        done.wait(STOP_WAIT_S)


def _run(solver: Any, model: Any, deadline: float) -> tuple[bool, Any]:
    """``solver.solve(model)`` on a thread; Ctrl-C stops the search and is
    raised here. ``(finished by deadline + WAIT_S, status)``."""
    box: dict[str, Any] = {}
    done = threading.Event()

    def work() -> None:
        try:
            box["status"] = solver.solve(model)
        except BaseException as e:  # re-raised in the caller's thread
            box["error"] = e
        finally:
            with _RUNNING_LOCK:
                _RUNNING.pop(done, None)
            done.set()

    with _RUNNING_LOCK:
        _RUNNING[done] = solver
    threading.Thread(target=work, daemon=True,
                     name="tasking-opt-cpsat").start()
    try:
        while not done.is_set():
            wait = deadline + WAIT_S - time.monotonic()
            if wait <= 0:
                solver.stop_search()
                done.wait(WAIT_S)
                break
            done.wait(min(wait, 0.25))
    except KeyboardInterrupt:
        solver.stop_search()
        done.wait(STOP_WAIT_S)
        raise
    if "error" in box:
        raise box["error"]
    return "status" in box, box.get("status")


def _terms(status: Any, has: bool, objective: float | None,
           bound: float | None, gap: float, deadline: float,
           ) -> tuple[Termination, SolutionStatus]:
    from ortools.sat.python import cp_model

    if status == cp_model.OPTIMAL:
        closed = (bound is not None and objective is not None
                  and bound - objective <= CLOSED_TOL * max(1.0, abs(bound)))
        # CP-SAT says OPTIMAL at its relative gap limit too
        term = (Termination.OPTIMAL if closed or gap <= 0
                else Termination.GAP)
    elif status == cp_model.INFEASIBLE:
        term = Termination.INFEASIBLE
    elif status == cp_model.MODEL_INVALID:
        term = Termination.ERROR
    elif time.monotonic() >= deadline - 2 * CPSAT_EXIT_S - WAIT_S:
        term = Termination.TIME_LIMIT
    else:
        term = Termination.UNKNOWN
    if not has:
        return term, SolutionStatus.NONE
    return term, (SolutionStatus.OPTIMAL if term == Termination.OPTIMAL
                  else SolutionStatus.FEASIBLE)


def solve_cpsat(
    model: LinearModel,
    *,
    time_limit: float = math.inf,
    gap: float = 1e-4,
    threads: int | None = None,
    seed: int = 0,
    verbose: bool = False,
    warm_start: NDArray[np.float64] | None = None,
) -> HighsOutcome:
    """Solve ``model`` (maximise) with CP-SAT.

    Parameters
    ----------
    model
        The model (integral matrix, finite column bounds).
    time_limit
        Wall-clock seconds, counted from the call (the model's translation
        included).
    gap
        CP-SAT's ``relative_gap_limit``: it stops once its bound is within
        this share of its plan.
    threads
        CP-SAT search workers (None: :data:`DEFAULT_WORKERS`). One worker
        is deterministic; with several, a proven optimum has the same
        value on every run but can be another plan of that value, and a
        cut run depends on the timing.
    seed, verbose
        CP-SAT's random seed and search log.
    warm_start
        A full feasible column vector, given as CP-SAT's solution hint.

    Returns
    -------
    HighsOutcome
        Termination and status in our terms; ``objective`` is the unscaled
        value of the returned vector, ``bound`` a valid bound of the
        unscaled problem (None where CP-SAT has none).

    Raises
    ------
    SolverError
        A model CP-SAT cannot take (:func:`to_cpsat`) or one it calls
        invalid.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import random_instance
    >>> from tasking_opt.solvers.milp.formulations.build import build
    >>> inst, _ = random_instance(6, horizon=900, seed=1)
    >>> out = solve_cpsat(build(inst, "clique", "nominal").model, threads=1)
    >>> out.termination.value, round(out.objective, 6)
    ('optimal', 6.0)
    """
    from ortools.sat.python import cp_model

    deadline = time.monotonic() + time_limit
    cm = to_cpsat(model)
    if warm_start is not None:
        hint = np.rint(np.asarray(warm_start, dtype=np.float64))
        cm.model.proto.solution_hint.vars.extend(range(model.num_cols))
        cm.model.proto.solution_hint.values.extend(
            hint.astype(np.int64).tolist())
    solver = cp_model.CpSolver()
    _set_parameters(solver, deadline - time.monotonic(), gap, threads,
                    seed, verbose)
    finished, status = (
        _run(solver, cm.model, deadline)
        if deadline - time.monotonic() > CPSAT_EXIT_S else (False, None))
    if not finished:
        return HighsOutcome(
            Termination.TIME_LIMIT, SolutionStatus.NONE, None, None, None,
            float(time_limit), {"cpsat_status": "stopped at the deadline"})
    if status == cp_model.MODEL_INVALID:
        raise SolverError(f"CP-SAT calls the model invalid: "
                          f"{cm.model.validate()}")
    return _outcome(model, cm, solver, status, gap, deadline)


def _outcome(model: LinearModel, cm: CpsatModel, solver: Any, status: Any,
             gap: float, deadline: float) -> HighsOutcome:
    """What a finished run returned: the vector, its unscaled value, the
    unscaled bound, the statuses and details."""
    from ortools.sat.python import cp_model

    resp = solver.response_proto
    has = status in (cp_model.OPTIMAL, cp_model.FEASIBLE)
    values = (np.asarray(resp.solution, dtype=np.float64) if has else None)
    obj = (float(model.objective() @ values) + model.offset
           if values is not None else None)
    bound = None
    if status != cp_model.INFEASIBLE and math.isfinite(
            solver.best_objective_bound):
        bound = (float(solver.best_objective_bound) / cm.scale + cm.slack
                 + model.offset)
        if obj is not None:
            bound = max(bound, obj)  # rounding can put it a hair below
    term, sol = _terms(status, has, obj, bound, gap, deadline)
    details: dict[str, Any] = {
        "cpsat_status": solver.status_name(status),
        "rows": model.num_rows, "cols": model.num_cols,
        "at_most_one": cm.at_most_one, "linear_rows": cm.linear,
        "workers": int(solver.parameters.num_workers),
        "branches": int(solver.num_branches),
        "conflicts": int(solver.num_conflicts),
    }
    return HighsOutcome(term, sol, values, obj, bound,
                        float(solver.wall_time), details)
