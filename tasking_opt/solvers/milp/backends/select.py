"""Solve a model with the front end the options name, and pick the engine
of each sub-problem.

HiGHS (branch and bound on the LP) and CP-SAT (clause learning with a
portfolio of search workers) win on different models: CP-SAT on small
dense ones, where many windows overlap and the LP bound is weak, HiGHS on
big sparse ones, where its LP and cuts carry the proof.
:func:`pick_engine` decides by the model's traits, with thresholds set by
``benchmarks/bench_engines.py`` (docs/benchmarks.md has its figures).
"""

from __future__ import annotations

from typing import Any

from ....exceptions import SolverError
from ..formulations.model import LinearModel
from ..options import HighsSettings
from .highs import HighsOutcome, solve_highs

__all__ = [
    "CPSAT_MAX_COLLECTS", "CPSAT_MIN_DENSITY", "ENGINES", "pick_engine",
    "solve_model",
]

ENGINES = ("auto", "highs", "cpsat")
#: ``engine="auto"`` gives a model to CP-SAT when it holds at most this
#: many collects ...
CPSAT_MAX_COLLECTS = 1_500
#: ... and at least this many conflict pairs per collect (dense: a collect
#: conflicts with many others, the LP bound is weak and HiGHS branches
#: for minutes); else to HiGHS. Cold runs of 30 s (bench_engines.py):
#: CP-SAT proved the 1,252-collect day (31.6 pairs per collect) in 4.9 s
#: against HiGHS's 13.1 s and ended the 1,412-collect one (40.5) at
#: 335.8 / 337.8 against 333.2 / 339.8; HiGHS was as good or better on
#: every model of 2,268 collects or more and on every sparser one.
CPSAT_MIN_DENSITY = 30.0


def pick_engine(engine: str, collects: int, pairs: int | None) -> str:
    """The engine (``"highs"`` or ``"cpsat"``) for a model of ``collects``
    collects and ``pairs`` conflict pairs between them (None: not known,
    HiGHS under ``"auto"``).

    Examples
    --------
    >>> pick_engine("auto", 1_300, 80_000), pick_engine("auto", 1_300, 900)
    ('cpsat', 'highs')
    >>> pick_engine("auto", 60_000, 10**7), pick_engine("cpsat", 10, None)
    ('highs', 'cpsat')
    """
    if engine not in ENGINES:
        raise SolverError(f"engine must be one of {ENGINES}, got {engine!r}")
    if engine != "auto":
        return engine
    if pairs is None or collects == 0 or collects > CPSAT_MAX_COLLECTS:
        return "highs"
    return "cpsat" if pairs / collects >= CPSAT_MIN_DENSITY else "highs"


def solve_model(
    frontend: str, model: LinearModel, highs: HighsSettings,
    time_limit: float, warm: Any = None, stop_at: float | None = None,
) -> HighsOutcome:
    """Solve ``model`` with ``frontend`` (``"highs"``, ``"cpsat"``,
    ``"pyomo"`` or ``"cvxpy"``) within ``time_limit`` s.

    The highspy and CP-SAT front ends take the warm start ``warm`` (CP-SAT
    as its solution hint); only highspy takes the presolve setting. The
    others pass gap, threads, seed and verbosity. highspy also stops once
    its incumbent is worth ``stop_at`` (a bound known from elsewhere).
    """
    if frontend == "highs":
        return solve_highs(model, time_limit=time_limit, warm_start=warm,
                           stop_at=stop_at, **highs.kwargs())
    if frontend == "cpsat":
        from .cpsat import solve_cpsat

        return solve_cpsat(model, time_limit=time_limit, warm_start=warm,
                           gap=highs.gap, threads=highs.threads,
                           seed=highs.seed, verbose=highs.verbose)
    if frontend == "pyomo":
        from .pyomo import solve_pyomo

        return solve_pyomo(model, highs, time_limit)
    from .cvxpy import solve_cvxpy

    return solve_cvxpy(model, highs, time_limit)
