"""Solve a model with the front end the options name."""

from __future__ import annotations

from typing import Any

from ..formulations.model import LinearModel
from ..options import HighsSettings
from .highs import HighsOutcome, solve_highs

__all__ = ["solve_model"]


def solve_model(
    frontend: str, model: LinearModel, highs: HighsSettings,
    time_limit: float, warm: Any = None,
) -> HighsOutcome:
    """Solve ``model`` with ``frontend`` (``"highs"``, ``"pyomo"`` or
    ``"cvxpy"``) within ``time_limit`` s.

    Only the highspy front end takes the warm start ``warm`` and the
    presolve setting; the others pass gap, threads, seed and verbosity.
    """
    if frontend == "highs":
        return solve_highs(model, time_limit=time_limit, warm_start=warm,
                           **highs.kwargs())
    if frontend == "pyomo":
        from .pyomo import solve_pyomo

        return solve_pyomo(model, highs, time_limit)
    from .cvxpy import solve_cvxpy

    return solve_cvxpy(model, highs, time_limit)
