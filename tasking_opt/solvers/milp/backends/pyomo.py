"""The Pyomo front end: the same model with named variable families.

Every column block of the :class:`~.model.LinearModel` becomes an indexed
``Var`` (``x``, ``wait_suffix``, ``enter_window``...) and every row block an
indexed ``Constraint`` (``one_per_target``, ``conflict``, ``suffix_node``...),
so the model reads like the formulation on paper and can be written or
handed to any Pyomo solver. Pyomo creates Python objects per variable and
per term, so this front end is for small and medium models; the highspy
front end (:mod:`.highs`) builds the same model from the arrays for big
ones.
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

__all__ = ["solve_pyomo", "to_pyomo"]


def to_pyomo(model: LinearModel) -> Any:
    """A ``pyomo.environ.ConcreteModel`` equal to ``model``.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> from tasking_opt.solvers.milp.formulations.build import build
    >>> b = build(chain_instance(3), "pairwise", "nominal")
    >>> pm = to_pyomo(b.model)
    >>> len(pm.x)
    3
    """
    import pyomo.environ as pyo
    from pyomo.core.expr.numeric_expr import LinearExpression

    pm = pyo.ConcreteModel(name="tasking")
    cols: list[Any] = []
    for blk in model.columns:
        lo, hi = blk.lower, blk.upper

        def bounds(_m: Any, i: int, lo: Any = lo, hi: Any = hi) -> tuple:
            return (
                None if math.isinf(lo[i]) else float(lo[i]),
                None if math.isinf(hi[i]) else float(hi[i]),
            )

        var = pyo.Var(
            range(blk.size),
            domain=pyo.Binary if blk.integer else pyo.Reals,
            bounds=bounds,
        )
        pm.add_component(blk.name, var)
        cols.extend(var[i] for i in range(blk.size))

    a = model.matrix()
    rlo, rhi = model.row_lower, model.row_upper
    for blk in model.rows:

        def rule(_m: Any, r: int, off: int = blk.offset) -> Any:
            g = off + r
            s, e = a.indptr[g], a.indptr[g + 1]
            if s == e:
                return pyo.Constraint.Skip
            expr = LinearExpression(
                constant=0.0,
                linear_coefs=a.data[s:e].tolist(),
                linear_vars=[cols[j] for j in a.indices[s:e]],
            )
            lo = None if math.isinf(rlo[g]) else float(rlo[g])
            hi = None if math.isinf(rhi[g]) else float(rhi[g])
            if lo is not None and lo == hi:
                return expr == lo
            return pyo.inequality(lo, expr, hi)

        pm.add_component(blk.name, pyo.Constraint(range(blk.size), rule=rule))

    c = model.objective()
    nz = np.flatnonzero(c)
    pm.reward = pyo.Objective(
        expr=LinearExpression(
            constant=float(model.offset),
            linear_coefs=c[nz].tolist(),
            linear_vars=[cols[j] for j in nz],
        ),
        sense=pyo.maximize,
    )
    pm._columns = cols  # column order, to read the solution back
    return pm


def solve_pyomo(
    model: LinearModel,
    settings: HighsSettings,
    time_limit: float = math.inf,
) -> HighsOutcome:
    """Build the Pyomo model and solve it with Pyomo's HiGHS interface,
    with the gap, threads, seed and verbosity of ``settings``, within
    ``time_limit`` s.

    Pyomo's HiGHS interface has no warm-start hook, so none is passed.
    Pyomo's model build cannot be interrupted, so with a finite limit the
    build and the solve run on a worker thread (:func:`~.highs.run_by`):
    at the deadline the outcome is ``TIME_LIMIT`` without a solution.
    """
    t0 = time.perf_counter()
    if not math.isfinite(time_limit):
        return _solve(model, settings, time_limit, t0)
    finished, out = run_by(
        lambda: _solve(model, settings, time_limit, t0),
        time.monotonic() + time_limit)
    if not finished or out is None:
        return HighsOutcome(
            Termination.TIME_LIMIT, SolutionStatus.NONE, None, None, None,
            time.perf_counter() - t0,
            {"pyomo_termination": "abandoned at the deadline"})
    return out


def _solve(model: LinearModel, settings: HighsSettings, time_limit: float,
           t0: float) -> HighsOutcome:
    """Build and solve (the work :func:`solve_pyomo` may run on a
    thread)."""
    from pyomo.contrib.solver.common.results import (
        SolutionStatus as PS,
    )
    from pyomo.contrib.solver.common.results import (
        TerminationCondition as TC,
    )
    from pyomo.contrib.solver.solvers.highs import Highs

    pm = to_pyomo(model)
    build = time.perf_counter() - t0
    opt = Highs()
    kw: dict[str, Any] = {
        "tee": settings.verbose, "rel_gap": settings.gap,
        "load_solutions": False,
        "raise_exception_on_nonoptimal_result": False,
        "solver_options": {"random_seed": int(settings.seed)},
    }
    if math.isfinite(time_limit):
        # the build counts against the limit
        kw["time_limit"] = max(float(time_limit - build), 0.01)
    if settings.threads is not None:
        kw["threads"] = int(settings.threads)
    res = opt.solve(pm, **kw)
    tc, ps = res.termination_condition, res.solution_status
    has = ps in (PS.feasible, PS.optimal)
    values = None
    if has:
        res.solution_loader.load_vars()
        values = np.array([v.value or 0.0 for v in pm._columns])
    bound = res.objective_bound
    bound = None if bound is None or not math.isfinite(bound) else bound
    obj = res.incumbent_objective if has else None
    if tc not in (TC.convergenceCriteriaSatisfied, TC.maxTimeLimit):
        bound = None  # an unknown end proves nothing
    if tc == TC.convergenceCriteriaSatisfied:
        exact = bound is not None and obj is not None and (
            bound - obj <= 1e-6 * max(1.0, abs(bound))
        )
        term = Termination.OPTIMAL if exact else Termination.GAP
    elif tc == TC.maxTimeLimit:
        term = Termination.TIME_LIMIT
    elif tc in (TC.provenInfeasible, TC.infeasibleOrUnbounded):
        term = Termination.INFEASIBLE
    else:
        term = Termination.UNKNOWN
    status = (
        SolutionStatus.NONE if not has
        else SolutionStatus.OPTIMAL if term == Termination.OPTIMAL
        else SolutionStatus.FEASIBLE
    )
    return HighsOutcome(
        term, status, values, obj, bound, time.perf_counter() - t0,
        {"pyomo_build_s": round(build, 3),
         "pyomo_termination": str(tc.name)},
    )
