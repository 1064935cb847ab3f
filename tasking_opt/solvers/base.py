"""The solver interface: options, the Result type and the registry.

Every solver is a class with a ``name``, a one-line ``description``, a table
of its own :class:`Option` s and a ``solve(instance, params)`` method. It is
registered with :func:`register` and reached through
:func:`tasking_opt.solvers.solve`. Whatever a backend says its objective is,
:func:`make_result` re-scores the plan with the shared scorer and refuses an
infeasible plan, so all solvers are comparable.
"""

from __future__ import annotations

import enum
import math
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol

import numpy as np
from numpy.typing import NDArray

from ..evaluate import CVAR_ALPHA, Score, score
from ..exceptions import SolverError
from ..instance import Instance
from ..plan import Plan
from .downlinks import schedule_downlinks

__all__ = [
    "BACKUP_OPTIONS",
    "COMMON_OPTIONS",
    "FLOOR_GRACE_S",
    "OBJECTIVES",
    "RISK_OPTIONS",
    "SCENARIO_OBJECTIVES",
    "Option",
    "Result",
    "SolutionStatus",
    "SolveParams",
    "Solver",
    "SolverBase",
    "Termination",
    "Timer",
    "collect_weights",
    "make_result",
    "max_collects_of",
    "register",
    "target_best",
    "trivial_bound",
]

OBJECTIVES = ("nominal", "expected", "scenario", "cvar", "mean-risk")
#: Objectives that read the planning scenarios themselves, not p alone.
SCENARIO_OBJECTIVES = ("scenario", "cvar", "mean-risk")


class Termination(enum.Enum):
    """Why the solver stopped."""

    OPTIMAL = "optimal"
    TIME_LIMIT = "time_limit"
    ITERATION_LIMIT = "iteration_limit"
    GAP = "gap"  # stopped at the requested relative gap
    CONVERGED = "converged"  # an iterative bound stopped improving
    HEURISTIC = "heuristic"  # a method with no optimality notion finished
    INFEASIBLE = "infeasible"
    ERROR = "error"
    UNKNOWN = "unknown"


class SolutionStatus(enum.Enum):
    """What the solver holds."""

    NONE = "none"
    FEASIBLE = "feasible"
    OPTIMAL = "optimal"


@dataclass(frozen=True)
class Option:
    """A solver option: a solver's own, or one of :data:`COMMON_OPTIONS`.

    Parameters
    ----------
    type
        Python type the value is converted to (``int``, ``float``, ``str``,
        ``bool``).
    default
        Default value.
    help
        One line for ``tasking-opt solvers``.
    choices
        Allowed values, if a fixed set.
    check
        Predicate on the converted value, with ``check_msg`` saying the rule.
    """

    type: type
    default: Any
    help: str
    choices: tuple[Any, ...] | None = None
    check: Callable[[Any], bool] | None = None
    check_msg: str = ""

    def convert(self, solver: str | None, name: str, value: Any) -> Any:
        """``value`` as ``type``, checked against ``choices`` and ``check``.

        Strings (the CLI's ``-O key=value``, ``compare`` specs) convert like
        TOML or Python values, so every source of an option gets the same
        checks and the same messages.

        Parameters
        ----------
        solver
            The solver's name, for the message (None: no solver named).
        name
            The option's name.
        value
            What the user gave.

        Raises
        ------
        SolverError
            ``option NAME of solver SOLVER must ...; got VALUE``.

        Examples
        --------
        >>> COMMON_OPTIONS["gap"].convert("milp", "gap", "0.01")
        0.01
        >>> COMMON_OPTIONS["seed"].convert("milp", "seed", "-1")
        Traceback (most recent call last):
        ...
        tasking_opt.exceptions.SolverError: option 'seed' of solver 'milp' \
must be >= 0; got '-1'
        """
        what = f"option {name!r}" + (
            "" if solver is None else f" of solver {solver!r}")
        try:
            if self.type is bool and isinstance(value, str):
                if value.lower() not in ("true", "false", "1", "0"):
                    raise ValueError(value)
                out: Any = value.lower() in ("true", "1")
            elif self.type in (int, float) and isinstance(value, bool):
                raise ValueError(value)
            else:
                out = self.type(value)
            if self.type is int and isinstance(value, float) and value != out:
                raise ValueError(value)
        except (TypeError, ValueError, OverflowError):
            raise SolverError(
                f"{what} must be {self.type.__name__}, got {value!r}"
            ) from None
        if self.type is float and math.isnan(out):
            raise SolverError(f"{what} is NaN")
        if self.choices is not None and out not in self.choices:
            raise SolverError(
                f"{what} must be one of "
                f"{', '.join(map(str, self.choices))}; got {value!r}"
            )
        if self.check is not None and not self.check(out):
            raise SolverError(f"{what} {self.check_msg}; got {value!r}")
        return out


#: The options every solver takes, converted and checked like a solver's
#: own (``initial_plan``, a :class:`~tasking_opt.plan.Plan`, is the one
#: common option that is no :class:`Option`).
COMMON_OPTIONS: dict[str, Option] = {
    "time_limit": Option(
        float, math.inf, "wall-clock limit, s (inf: none)",
        check=lambda x: x > 0, check_msg="must be > 0 s"),
    "seed": Option(
        int, 0, "seed for any randomness",
        check=lambda x: x >= 0, check_msg="must be >= 0"),
    "threads": Option(
        int, None, "threads a backend may use (default: its own)",
        check=lambda x: x >= 1, check_msg="must be >= 1"),
    "gap": Option(
        float, 1e-4, "relative optimality gap at which exact methods stop",
        check=lambda x: 0 <= x < 1, check_msg="must be in [0, 1)"),
    "verbose": Option(bool, False, "print the backend's log"),
}


#: Backup collects, for the solvers that can plan them.
BACKUP_OPTIONS: dict[str, Option] = {
    "max_collects_per_target": Option(
        int, 1, "collects one target may hold (1: the paper's problem; "
        "more: backups, the reward counts once per scenario)",
        check=lambda x: x >= 1, check_msg="must be >= 1"),
}

#: The risk objectives' settings (``cvar`` and ``mean-risk``).
RISK_OPTIONS: dict[str, Option] = {
    "cvar_alpha": Option(
        float, CVAR_ALPHA, "CVaR level: the worst alpha share of the "
        "planning scenarios",
        check=lambda x: 0 < x <= 1, check_msg="must be in (0, 1]"),
    "risk_weight": Option(
        float, 1.0, "mean-risk: maximise mean + risk_weight x CVaR",
        check=lambda x: 0 <= x < math.inf, check_msg="must be >= 0 and finite"),
}


@dataclass(frozen=True)
class SolveParams:
    """Options common to every solver, plus the solver's own.

    Parameters
    ----------
    time_limit
        Wall-clock limit, s (inf: none).
    seed
        Seed for any randomness.
    threads
        Threads a backend may use (None: its default).
    gap
        Relative optimality gap at which exact methods stop.
    verbose
        Print the backend's log.
    initial_plan
        Warm start, where the method can use one.
    options
        Solver-specific options, already converted and checked.
    """

    time_limit: float = math.inf
    seed: int = 0
    threads: int | None = None
    gap: float = 1e-4
    verbose: bool = False
    initial_plan: Plan | None = None
    options: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        # the same conversion and checks as make_params, for direct use
        for key, opt in COMMON_OPTIONS.items():
            value = getattr(self, key)
            if value is not None or opt.default is not None:
                object.__setattr__(self, key, opt.convert(None, key, value))

    def settings(self) -> dict[str, Any]:
        """JSON-able record of these settings, for the plan file."""
        out: dict[str, Any] = {
            "time_limit": None if math.isinf(self.time_limit)
            else self.time_limit,
            "seed": self.seed,
            "threads": self.threads,
            "gap": self.gap,
        }
        out.update(self.options)
        return out


@dataclass(frozen=True)
class Result:
    """What a solver returns.

    Attributes
    ----------
    solver
        Registered solver name.
    termination
        Why it stopped.
    status
        What it holds (none, feasible, optimal).
    plan
        The plan (empty when ``status`` is NONE).
    objective_kind
        Which objective the solver optimised: nominal, expected, scenario.
    objective
        That objective for ``plan``, computed by the shared scorer.
    bound
        Upper bound on the objective, where the method has one.
    runtime
        Wall-clock seconds, model building included.
    score
        The shared scorer's full verdict on the plan.
    solver_version
        Backend version string.
    details
        Anything else (node count, iterations, log lines, gap...).
    """

    solver: str
    termination: Termination
    status: SolutionStatus
    plan: Plan
    objective_kind: str
    objective: float
    bound: float | None
    runtime: float
    score: Score
    solver_version: str = ""
    details: Mapping[str, Any] = field(default_factory=dict)

    @property
    def gap(self) -> float | None:
        """Relative gap ``(bound - objective) / bound``, if a finite bound
        exists (a run stopped before its first bound has none to offer).

        Examples
        --------
        >>> from dataclasses import replace
        >>> from tasking_opt.engine.synthetic import chain_instance
        >>> from tasking_opt.solvers import solve
        >>> res = solve(chain_instance(3), solver="greedy")
        >>> replace(res, bound=4.0).gap, replace(res, bound=math.inf).gap
        (0.25, None)
        """
        if self.bound is None or not math.isfinite(self.bound):
            return None
        if self.bound <= 0:
            return 0.0
        return max(0.0, (self.bound - self.objective) / abs(self.bound))

    def summary(self) -> str:
        """A short fixed-width block for the CLI."""
        rows = [
            ("solver", self.solver),
            ("termination", self.termination.value),
            ("status", self.status.value),
            ("collects", str(len(self.plan))),
            (f"objective ({self.objective_kind})", f"{self.objective:.4f}"),
            ("bound", "-" if self.bound is None else f"{self.bound:.4f}"),
            ("gap", "-" if self.gap is None else f"{100 * self.gap:.3f} %"),
            ("nominal reward", f"{self.score.nominal:.4f}"),
            ("expected reward", f"{self.score.expected:.4f}"),
            ("runtime", f"{self.runtime:.2f} s"),
        ]
        width = max(len(k) for k, _ in rows)
        return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


class Solver(Protocol):  # pragma: no cover - protocol
    """What every registered solver provides."""

    name: ClassVar[str]
    description: ClassVar[str]
    options: ClassVar[Mapping[str, Option]]

    def available(self) -> bool: ...

    def solve(self, instance: Instance, params: SolveParams) -> Result: ...


class SolverBase:
    """What the registered solvers share: each sets ``name``,
    ``description`` and ``options`` and writes ``solve``."""

    name: ClassVar[str]
    description: ClassVar[str]
    options: ClassVar[Mapping[str, Option]] = {}
    #: Whether :func:`~tasking_opt.solvers.solve` first runs the solver on
    #: a tiny day shaped like the instance where the limit is finite, so
    #: that its compiled kernels load before its clock starts: set by the
    #: solvers whose plan depends on the time they had.
    warm_up: ClassVar[bool] = False

    def available(self) -> bool:
        """Whether the solver's backend is installed (pure Python: yes)."""
        return True


SOLVERS: dict[str, type] = {}


def register(cls: type) -> type:
    """Class decorator: add a solver to the registry under ``cls.name``."""
    name = cls.name  # type: ignore[attr-defined]
    if name in SOLVERS and SOLVERS[name] is not cls:
        raise SolverError(f"solver {name!r} registered twice")
    SOLVERS[name] = cls
    return cls


#: Seconds past its time limit that a run cut by it may spend on its
#: greedy floor (the ``probability`` greedy plan, which a cut run returns
#: where it is worth more): the whole plan on small days (milliseconds),
#: a prefix of it on the largest (736,373 collects: about 13 s a plan).
FLOOR_GRACE_S = 0.25


class Timer:
    """Wall clock since construction, and the time left of a limit."""

    def __init__(self, limit: float = math.inf) -> None:
        self.t0 = time.perf_counter()
        self.limit = limit

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    @property
    def remaining(self) -> float:
        return self.limit - self.elapsed

    def expired(self) -> bool:
        return self.elapsed >= self.limit

    def deadline(self, grace: float = 0.0) -> float | None:
        """The :func:`time.monotonic` value at which the limit is reached,
        plus ``grace`` s (None without a limit): the deadline of a step
        that reads that clock instead of this one.

        Examples
        --------
        >>> Timer().deadline() is None
        True
        >>> d = Timer(10.0).deadline(0.5) - time.monotonic()
        >>> 10.0 < d <= 10.5
        True
        """
        if not math.isfinite(self.limit):
            return None
        return time.monotonic() + self.remaining + grace

    def held_back(self, seconds: float) -> Timer:
        """This clock (same start) with a limit ``seconds`` earlier: the
        clock of a stage that leaves that much for the work after it.

        Examples
        --------
        >>> t = Timer(10.0)
        >>> t.held_back(4.0).limit, t.held_back(4.0).t0 == t.t0
        (6.0, True)
        """
        out = Timer(self.limit - seconds)
        out.t0 = self.t0
        return out


def run_on_own_thread(h: Any) -> None:
    """``h.run()`` (a ``highspy.Highs``) on a thread of its own, waiting
    for it.

    HiGHS keeps one task scheduler per thread, sized by the ``threads``
    option of the first run in that thread: a later run there asking for
    another count fails at once (``kError``, model status not set). A run
    on a fresh thread works whatever ran before in the caller's.
    """
    t = threading.Thread(target=h.run, daemon=True, name="tasking-opt-run")
    t.start()
    t.join()


def collect_weights(instance: Instance, kind: str) -> NDArray[np.float64]:
    """Per-collect objective weight: reward (``nominal``), else reward x p.

    ``expected`` and the scenario objectives share the weight: with at most
    one collect per target the mean realised reward over scenarios is the
    sum of reward x p (heuristics use it as their guide for ``cvar`` too).
    """
    r = np.asarray(instance.collect_reward, dtype=np.float64)
    return r if kind == "nominal" else r * instance.p


def target_best(
    target: NDArray[np.integer], weight: NDArray[np.float64], num_targets: int
) -> NDArray[np.float64]:
    """Best collect weight of each target (0 for a target without collects).

    Examples
    --------
    >>> target_best(np.array([0, 0, 2]), np.array([1.0, 3.0, 2.0]), 4)
    array([3., 0., 2., 0.])
    """
    best = np.zeros(num_targets)
    np.maximum.at(best, target, weight)
    return best


def trivial_bound(instance: Instance, kind: str) -> float:
    """Sum over targets of their best collect's weight (always valid)."""
    w = collect_weights(instance, kind)
    return float(
        target_best(instance.collects.target, w, instance.num_targets).sum()
    )


def objective_of(s: Score, kind: str, risk_weight: float = 1.0) -> float:
    """The value of objective ``kind`` in a score (CVaR at the score's
    level; ``mean-risk`` is mean + ``risk_weight`` x CVaR)."""
    return {
        "nominal": s.nominal,
        "expected": s.expected,
        "scenario": s.planning_mean,
        "cvar": s.planning_cvar,
        "mean-risk": s.planning_mean + risk_weight * s.planning_cvar,
    }[kind]


def max_collects_of(params: SolveParams) -> int:
    """The plan's collects-per-target allowance (1 unless the solver takes
    :data:`BACKUP_OPTIONS` and the user raised it)."""
    return int(params.options.get("max_collects_per_target", 1))


def make_result(
    name: str,
    instance: Instance,
    plan: Plan,
    *,
    objective_kind: str,
    termination: Termination,
    status: SolutionStatus,
    bound: float | None,
    runtime: float,
    params: SolveParams,
    solver_version: str = "",
    details: Mapping[str, Any] | None = None,
    resources_planned: bool = False,
) -> Result:
    """Score ``plan`` with the shared scorer and wrap it in a Result.

    On an instance with onboard resources, the plan of a solver that
    plans collects only (``resources_planned`` False) gets its downlinks
    and loses the collects its storage or battery cannot carry
    (:func:`~tasking_opt.solvers.downlinks.schedule_downlinks`): its
    bound still holds (the resources only remove plans), an optimal claim
    does not when a collect was dropped (the status is then feasible, and
    an optimal or gap termination becomes heuristic).

    Raises
    ------
    SolverError
        If the plan is infeasible (a solver bug, never passed on).
    """
    if objective_kind not in OBJECTIVES:
        raise SolverError(f"unknown objective {objective_kind!r}")
    plan = Plan(
        plan.collects,
        solver=name,
        settings=params.settings(),
        instance_fingerprint=instance.fingerprint,
        max_collects_per_target=max_collects_of(params),
        downlinks=plan.downlinks,
    ).with_sequences(instance)  # a fleet plan: one sequence per satellite
    details = dict(details or {})
    if instance.onboard is not None and not resources_planned:
        flown = schedule_downlinks(instance, plan)
        dropped = len(plan) - len(flown)
        details["downlinks"] = {"scheduled": int(flown.downlinks.size),
                                "collects_dropped": int(dropped)}
        if dropped and status is SolutionStatus.OPTIMAL:
            status = SolutionStatus.FEASIBLE
        if dropped and termination in (Termination.OPTIMAL, Termination.GAP):
            # what the solver proved was of the plan before the repair
            termination = Termination.HEURISTIC
        plan = flown
    s = score(plan, instance,
              alpha=float(params.options.get("cvar_alpha", CVAR_ALPHA)))
    if not s.feasible:
        raise SolverError(
            f"solver {name!r} returned an infeasible plan: {s.reason}"
        )
    return Result(
        solver=name,
        termination=termination,
        status=status,
        plan=plan,
        objective_kind=objective_kind,
        objective=objective_of(
            s, objective_kind, float(params.options.get("risk_weight", 1.0))),
        bound=bound,
        runtime=runtime,
        score=s,
        solver_version=solver_version,
        details=details,
    )
