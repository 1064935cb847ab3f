"""Solvers: one entry point, :func:`solve`, over a registry of formulations.

>>> from tasking_opt.engine.synthetic import chain_instance
>>> res = solve(chain_instance(5), solver="greedy")
>>> res.status.value, res.objective
('feasible', 5.0)
"""

from __future__ import annotations

import importlib
import logging
import math
from dataclasses import replace
from typing import Any

from ..engine.synthetic import random_instance
from ..exceptions import SolverError
from ..instance import Instance
from ..plan import Plan
from .base import (
    COMMON_OPTIONS,
    SOLVERS,
    Option,
    Result,
    SolutionStatus,
    SolveParams,
    Termination,
    register,
)

__all__ = [
    "SOLVERS",
    "Option",
    "Result",
    "SolutionStatus",
    "SolveParams",
    "Termination",
    "register",
    "solve",
    "solver_names",
]

# Modules that register solvers; each imports its heavy backend lazily.
_MODULES = (
    "heuristics.greedy",
    "milp",
    "graph",
    "mdp",
)
_COMMON = {*COMMON_OPTIONS, "initial_plan"}


def _load() -> None:
    for mod in _MODULES:
        try:
            importlib.import_module(f"{__name__}.{mod}")
        except ModuleNotFoundError as exc:
            if exc.name != f"{__name__}.{mod}":
                raise


_COMPILED: list[bool] = []  # whether the compiled code is loaded
#: The warm-ups run in this process (:func:`_warm_key`).
_WARMED: set[tuple[Any, ...]] = set()
#: Targets of the tiny day a warm-up solves (:func:`_twin`).
TWIN_TARGETS = 6

log = logging.getLogger("tasking_opt")


def _twin(instance: Instance) -> Instance:
    """A tiny day shaped like ``instance``: as many satellites and
    planning scenarios, the same horizon, and its onboard resources where
    it has them. Its arrays have the dtypes of every instance (the
    :class:`~tasking_opt.instance.Instance` check fixes them), so the
    kernels it compiles are those the day calls."""
    twin, _ = random_instance(
        TWIN_TARGETS, horizon=instance.meta.horizon, seed=0,
        num_scenarios=instance.num_scenarios, num_evaluation=1,
        satellites=instance.num_satellites)
    if instance.onboard is not None:
        twin = twin.replace(onboard=instance.onboard)
    return twin


def _warm_key(instance: Instance, name: str,
              params: SolveParams) -> tuple[Any, ...]:
    """What decides which kernels a solve compiles: the solver and its
    options (they choose the code paths), a fleet, onboard resources."""
    opts = tuple(sorted((k, repr(v)) for k, v in params.options.items()))
    return (name, opts, instance.num_satellites,
            instance.onboard is not None)


def _load_compiled(instance: Instance, impl: Any = None,
                   params: SolveParams | None = None) -> None:
    """Load or compile the kernels a solve calls, before its clock starts.

    Numba's first load of compiled code takes about a second, which a
    short limit's greedy floor (:data:`~.base.FLOOR_GRACE_S`) would spend
    on it instead of the plan; on an empty cache (a fresh checkout) the
    compilation of a solver's kernels takes tens of seconds, and a solver
    that paces itself against its clock (``mdp``) would take its steps at
    depth 1 and return another plan than the same seed on a warm cache.

    The transition test is loaded for every solve. A solver that sets
    ``warm_up`` and runs under a finite limit first solves a tiny day
    shaped like ``instance`` (:func:`_twin`) with the same options, once
    per process and :func:`_warm_key`: that takes every code path, and so
    every kernel, of the solve to come. Without a limit the clock decides
    nothing, and the compilation is left to the solve."""
    if not instance.num_collects:
        return
    if not _COMPILED:
        instance.may_follow(0, 0)
        _COMPILED.append(True)
    if (impl is None or params is None or not getattr(impl, "warm_up", False)
            or not math.isfinite(params.time_limit)):
        return
    key = _warm_key(instance, impl.name, params)
    if key in _WARMED:
        return
    _WARMED.add(key)
    try:
        # without a limit: the paced code paths call the same kernels, and
        # compiling them on an empty cache takes up to a minute
        impl.solve(_twin(instance), replace(
            params, time_limit=math.inf, initial_plan=None, verbose=False))
    except Exception as exc:  # noqa: BLE001
        # the warm-up only moves compilation before the clock: a day it
        # cannot mimic compiles under the clock, as without it
        log.debug("warm-up of %s failed: %s", impl.name, exc)


def solver_names() -> list[str]:
    """Names of all registered solvers, sorted."""
    _load()
    return sorted(SOLVERS)


def get_solver(name: str) -> Any:
    """The solver class registered as ``name``."""
    _load()
    if name not in SOLVERS:
        raise SolverError(
            f"unknown solver {name!r} (known: {', '.join(sorted(SOLVERS))})"
        )
    return SOLVERS[name]


def make_params(name: str, **kw: Any) -> SolveParams:
    """Split, convert and check common and solver-specific options.

    Every value may be a string (the CLI's ``-O key=value``, a ``compare``
    spec) or a Python or TOML value; common options convert and fail like
    a solver's own (:meth:`Option.convert`).

    Parameters
    ----------
    name
        Registered solver name.
    **kw
        Common options (:data:`~.base.COMMON_OPTIONS` and
        ``initial_plan``) and the solver's own; ``None`` means the default.

    Returns
    -------
    SolveParams
        With every value converted.

    Raises
    ------
    SolverError
        Unknown solver or option, a value that does not convert or breaks
        the option's rule.

    Examples
    --------
    >>> p = make_params("greedy", gap="0.01", seed="3", threads="1")
    >>> p.gap, p.seed, p.threads
    (0.01, 3, 1)
    """
    cls = get_solver(name)
    own = {k: v for k, v in kw.items() if k not in _COMMON}
    spec = cls.options
    unknown = sorted(set(own) - set(spec))
    if unknown:
        known = ", ".join(sorted(set(spec) | _COMMON)) or "none"
        raise SolverError(
            f"unknown option {unknown[0]!r} for solver {name!r} "
            f"(known: {known})"
        )
    opts = {k: o.default for k, o in spec.items()}
    for k, v in own.items():
        if v is not None:
            opts[k] = spec[k].convert(name, k, v)
    common: dict[str, Any] = {
        k: COMMON_OPTIONS[k].convert(name, k, v) for k, v in kw.items()
        if k in COMMON_OPTIONS and v is not None
    }
    init = kw.get("initial_plan")
    if init is not None and not isinstance(init, Plan):
        raise SolverError("initial_plan must be a Plan")
    return SolveParams(options=opts, initial_plan=init, **common)


def solve(instance: Instance, solver: str = "milp", **options: Any) -> Result:
    """Solve ``instance`` with a registered solver.

    Parameters
    ----------
    instance
        The instance.
    solver
        Registered name (see :func:`solver_names`).
    **options
        Common options (``time_limit``, ``seed``, ``threads``, ``gap``,
        ``verbose``, ``initial_plan``) and the solver's own.

    Returns
    -------
    Result
        With the plan re-scored by the shared scorer.

    Raises
    ------
    SolverError
        Unknown solver, bad option, unavailable backend.
    """
    params = make_params(solver, **options)
    if params.initial_plan is not None:
        # a fleet's plan as the planners take it: one chain, the
        # satellites' sequences in satellite order (unchanged for one)
        params = replace(params, initial_plan=params.initial_plan
                         .with_sequences(instance))
    impl = get_solver(solver)()
    if not impl.available():
        raise SolverError(f"solver {solver!r} is not available here")
    _load_compiled(instance, impl, params)
    return impl.solve(instance, params)
