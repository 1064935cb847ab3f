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
from .highs import HighsOutcome

__all__ = ["solve_cvxpy", "to_cvxpy"]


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
    HiGHS proved optimality and None otherwise.
    """
    import cvxpy as cp

    t0 = time.perf_counter()
    prob, (xi, ii), (xc, cc) = to_cvxpy(model)
    opts: dict[str, Any] = {"mip_rel_gap": settings.gap,
                            "random_seed": int(settings.seed)}
    if math.isfinite(time_limit):
        opts["time_limit"] = max(float(time_limit), 0.01)
    if settings.threads is not None:
        opts["threads"] = int(settings.threads)
    try:
        prob.solve(solver=cp.HIGHS, verbose=settings.verbose, **opts)
    except cp.error.SolverError:
        return HighsOutcome(
            Termination.ERROR, SolutionStatus.NONE, None, None, None,
            time.perf_counter() - t0, {"cvxpy_status": "solver_error"},
        )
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
    if st == cp.OPTIMAL:
        term, status = Termination.OPTIMAL, SolutionStatus.OPTIMAL
    elif st == cp.USER_LIMIT:
        term = Termination.TIME_LIMIT
        status = (SolutionStatus.FEASIBLE if values is not None
                  else SolutionStatus.NONE)
    elif st in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
        term, status = Termination.INFEASIBLE, SolutionStatus.NONE
    else:
        term = Termination.UNKNOWN
        status = (SolutionStatus.FEASIBLE if values is not None
                  else SolutionStatus.NONE)
    obj = float(prob.value) if values is not None else None
    bound = obj if term == Termination.OPTIMAL else None
    return HighsOutcome(
        term, status, values, obj, bound, time.perf_counter() - t0,
        {"cvxpy_status": st},
    )
