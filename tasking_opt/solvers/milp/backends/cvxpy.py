"""The cvxpy front end: the same matrix model, solved through cvxpy.

A second, independent route to HiGHS (cvxpy canonicalises the problem
itself), used to cross-check the model and for users who already work in
cvxpy. Integer columns and continuous columns are two cvxpy variables; the
matrix is split column-wise between them.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from ...base import SolutionStatus, Termination
from ..formulations.model import LinearModel
from ..options import HighsSettings
from .highs import HighsOutcome, run_by

__all__ = ["cvxpy_status", "solve_cvxpy", "to_cvxpy"]


def to_cvxpy(model: LinearModel) -> tuple[Any, Any, Any]:
    """``(problem, x_int, x_cont)``: ``model`` as a cvxpy Problem."""
    import cvxpy as cp

    a = model.matrix().tocsc()
    integ = model.integrality
    ii, cc = np.flatnonzero(integ), np.flatnonzero(~integ)
    lo, hi = model.col_lower, model.col_upper
    xi = cp.Variable(ii.shape[0], integer=True, name="x") if ii.size else None
    xc = cp.Variable(cc.shape[0], name="flow") if cc.size else None
    expr: Any = 0
    cons: list[Any] = []
    cost = model.objective()
    obj: Any = float(model.offset)
    for var, cols in ((xi, ii), (xc, cc)):
        if var is None:
            continue
        expr = expr + a[:, cols] @ var
        obj = obj + cost[cols] @ var
        for arr, op in ((lo[cols], "lo"), (hi[cols], "hi")):
            fin = np.isfinite(arr)
            if fin.any():
                cons.append(
                    var[fin] >= arr[fin] if op == "lo" else var[fin] <= arr[fin]
                )
    rlo, rhi = model.row_lower, model.row_upper
    eq = np.isfinite(rlo) & (rlo == rhi)
    if model.num_rows:
        if eq.any():
            cons.append(expr[eq] == rlo[eq])
        for arr, op in ((rlo, "lo"), (rhi, "hi")):
            sel = np.isfinite(arr) & ~eq
            if sel.any():
                cons.append(
                    expr[sel] >= arr[sel] if op == "lo"
                    else expr[sel] <= arr[sel]
                )
    return cp.Problem(cp.Maximize(obj), cons), (xi, ii), (xc, cc)


def solve_cvxpy(
    model: LinearModel,
    settings: HighsSettings,
    time_limit: float = math.inf,
) -> HighsOutcome:
    """Solve ``model`` through cvxpy with its HiGHS backend, with the gap,
    threads, seed and verbosity of ``settings``, within ``time_limit`` s.

    cvxpy reports no dual bound of a MILP; the bound is the objective when
    HiGHS proved optimality and None otherwise. cvxpy's canonicalisation
    cannot be interrupted, so with a finite limit the build and the solve
    run on a worker thread (:func:`~.highs.run_by`): at the deadline the
    outcome is ``TIME_LIMIT`` without a solution. An inaccurate or unknown
    cvxpy status is ``UNKNOWN``; its values may be neither optimal nor
    feasible, and the caller checks them.
    """
    import cvxpy as cp

    t0 = time.perf_counter()
    deadline = time.monotonic() + time_limit

    def work() -> HighsOutcome:
        return _solve(model, settings, time_limit, t0)

    if not math.isfinite(time_limit):
        return work()
    try:
        finished, out = run_by(work, deadline)
    except cp.error.SolverError:
        finished, out = True, _failed(t0)
    if not finished or out is None:
        return HighsOutcome(
            Termination.TIME_LIMIT, SolutionStatus.NONE, None, None, None,
            time.perf_counter() - t0, {"cvxpy_status": "abandoned at the "
                                       "deadline (canonicalising or "
                                       "solving)"})
    return out


def _failed(t0: float) -> HighsOutcome:
    return HighsOutcome(
        Termination.ERROR, SolutionStatus.NONE, None, None, None,
        time.perf_counter() - t0, {"cvxpy_status": "solver_error"},
    )


def cvxpy_status(status: str) -> Termination:
    """cvxpy's problem status in our terms.

    Only a clean ``optimal`` is :attr:`Termination.OPTIMAL`; a limit is
    ``TIME_LIMIT``; ``optimal_inaccurate`` and anything unknown are
    ``UNKNOWN`` (cvxpy's HiGHS interface reports a stop at the time limit
    that way too).

    Examples
    --------
    >>> [cvxpy_status(s).value for s in ("optimal", "optimal_inaccurate",
    ...                                  "user_limit", "infeasible")]
    ['optimal', 'unknown', 'time_limit', 'infeasible']
    """
    import cvxpy as cp

    if status == cp.OPTIMAL:
        return Termination.OPTIMAL
    if status == cp.USER_LIMIT:
        return Termination.TIME_LIMIT
    if status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
        return Termination.INFEASIBLE
    return Termination.UNKNOWN


def _solve(model: LinearModel, settings: HighsSettings, time_limit: float,
           t0: float) -> HighsOutcome:
    """Build and solve (the work :func:`solve_cvxpy` may run on a
    thread)."""
    import cvxpy as cp

    prob, (xi, ii), (xc, cc) = to_cvxpy(model)
    opts: dict[str, Any] = {"mip_rel_gap": settings.gap,
                            "random_seed": int(settings.seed)}
    if math.isfinite(time_limit):
        # the build counts against the limit
        left = time_limit - (time.perf_counter() - t0)
        opts["time_limit"] = max(float(left), 0.01)
    if settings.threads is not None:
        opts["threads"] = int(settings.threads)
    try:
        prob.solve(solver=cp.HIGHS, verbose=settings.verbose, **opts)
    except cp.error.SolverError:
        return _failed(t0)
    st = prob.status
    values = None
    if st in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE, cp.USER_LIMIT) and (
        xi is None or xi.value is not None
    ):
        values = np.zeros(model.num_cols)
        if xi is not None:
            values[ii] = xi.value
        if xc is not None and xc.value is not None:
            values[cc] = xc.value
    term = cvxpy_status(st)
    if term == Termination.INFEASIBLE:
        values = None
    status = (SolutionStatus.NONE if values is None
              else SolutionStatus.OPTIMAL if term == Termination.OPTIMAL
              else SolutionStatus.FEASIBLE)
    obj = float(prob.value) if values is not None else None
    bound = obj if term == Termination.OPTIMAL else None
    return HighsOutcome(
        term, status, values, obj, bound, time.perf_counter() - t0,
        {"cvxpy_status": st},
    )
