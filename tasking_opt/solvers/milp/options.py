"""Typed settings of the ``milp`` solver, built and checked once.

:meth:`MilpOptions.from_params` turns the checked ``-O key=value`` options
of a :class:`~..base.SolveParams` into frozen objects: the settings every
HiGHS run shares (:class:`HighsSettings`), those of the decompositions
(:class:`LnsOptions`) and of Lagrangian fixing (:class:`FixingOptions`).
Defaults that depend on the method are resolved there: ``method="auto"``
becomes a concrete method by the day's size, and the LNS windows' model and
time limit follow the method.

>>> from tasking_opt.solvers import make_params
>>> o = MilpOptions.from_params(make_params("milp", method="lns"), "highs",
...                             num_collects=10)
>>> o.method, o.lns.formulation, o.lns.time
('lns', 'flow', 10.0)
>>> o = MilpOptions.from_params(make_params("milp"), "highs", 10)
>>> o.method, o.highs.presolve
('direct', 'auto')
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ...exceptions import SolverError
from ..base import SolveParams

__all__ = [
    "AUTO_DIRECT_MAX", "AUTO_WINDOW_ENGINE", "DIRECT_MAX_COLLECTS",
    "ENGINES", "FIX_AUTO_MAX",
    "FIX_MAX_COLLECTS", "FRONTENDS", "LNS_COLLECTS", "LNS_FLOW_SUB_S",
    "LNS_GROWTH", "LNS_SUB_S", "METHODS", "FixingOptions", "HighsSettings",
    "LnsOptions", "MilpOptions", "auto_method",
]

FRONTENDS = ("highs", "cpsat", "pyomo", "cvxpy")
#: Engines of the sub-problem MILPs (components, windows).
ENGINES = ("auto", "highs", "cpsat")
#: ``engine="auto"``: the engine of the LNS windows, by method (HiGHS for
#: the others). On the synthetic 5,000-target day lagrangian-fixing with
#: CP-SAT windows ended at 3600.6 / 3744.7 (3.85 %) after 600 s, with
#: HiGHS windows at 3565.2 / 3744.8 (4.80 %) (bench_cpsat.py --windows).
AUTO_WINDOW_ENGINE = {"lagrangian-fixing": "cpsat"}
METHODS = ("auto", "direct", "rolling", "lns", "lagrangian-fixing")

#: auto, highs front end: one MILP up to this many collects (with the
#: clique model HiGHS's feasibility jump and root still work there) ...
AUTO_DIRECT_MAX = 80_000
#: ... lagrangian-fixing up to this many (bigger days ran out of memory
#: in its LNS rounds), else lns.
FIX_AUTO_MAX = 200_000
#: Other front ends solve one model only (the decompositions call highspy
#: directly): auto picks direct for them at every size, and above this
#: many collects cvxpy's and Pyomo's model builds take minutes.
DIRECT_MAX_COLLECTS = 60_000
#: lagrangian-fixing decides the day by one MILP up to this many surviving
#: collects (beyond, HiGHS's presolve alone can outlast the limit).
FIX_MAX_COLLECTS = 30_000
#: LNS windows hold at most this many collects: small windows with short
#: limits try many more neighbourhoods than big ones in the same time.
LNS_COLLECTS = 600
#: Time limit of a window's MILP, s, on the pairwise and clique models ...
LNS_SUB_S = 2.0
#: ... and on the flow model, whose window MILPs take longer to prove.
LNS_FLOW_SUB_S = 10.0
#: A pass of windows that improves nothing doubles the window and its
#: limit, up to this many times the first size.
LNS_GROWTH = 4


def auto_method(frontend: str, num_collects: int) -> str:
    """The method ``method="auto"`` stands for on a day of this size.

    Examples
    --------
    >>> auto_method("highs", 1_000), auto_method("highs", 100_000)
    ('direct', 'lagrangian-fixing')
    >>> auto_method("highs", 300_000), auto_method("cvxpy", 70_000)
    ('lns', 'direct')
    """
    n = num_collects
    if frontend == "highs":
        return ("direct" if n <= AUTO_DIRECT_MAX
                else "lagrangian-fixing" if n <= FIX_AUTO_MAX
                else "lns")
    # the only method these front ends run: one model through them
    return "direct"


@dataclass(frozen=True)
class HighsSettings:
    """What every HiGHS run of one solve shares.

    ``gap`` is HiGHS's ``mip_rel_gap``; ``presolve`` is ``"auto"`` (off on
    big or dense models), ``"on"``, ``"off"`` or ``"noprobe"`` (on,
    without probing: the onboard throughput bound's models).
    """

    gap: float = 1e-4
    threads: int | None = None
    seed: int = 0
    verbose: bool = False
    presolve: str = "auto"

    def __post_init__(self) -> None:
        if self.presolve not in ("auto", "on", "off", "noprobe"):
            raise SolverError(
                "presolve must be auto, on, off or noprobe, got "
                f"{self.presolve!r}")

    def kwargs(self) -> dict[str, Any]:
        """Keyword arguments of :func:`~.backends.highs.solve_highs`."""
        return {"gap": self.gap, "threads": self.threads, "seed": self.seed,
                "verbose": self.verbose, "presolve": self.presolve}


def _window_time(formulation: str) -> float:
    return LNS_FLOW_SUB_S if formulation == "flow" else LNS_SUB_S


@dataclass(frozen=True)
class LnsOptions:
    """Settings of the decompositions (rolling horizon and LNS windows).

    Parameters
    ----------
    formulation
        Model of the LNS windows' MILPs.
    collects
        Most collects in one LNS window.
    time
        Time limit of each window's MILP, s; 0 stands for
        :data:`LNS_FLOW_SUB_S` on the flow model, :data:`LNS_SUB_S` on
        the others (the stored value is the resolved one).
    block
        Rolling horizon block, s; LNS windows start at half of it.
    overlap
        Rolling horizon look-ahead past each block, s.
    growth
        Windows grow at most this many times the first size.

    Examples
    --------
    >>> LnsOptions("clique").time, LnsOptions("flow", time=3.0).time
    (2.0, 3.0)
    """

    formulation: str = "flow"
    collects: int = LNS_COLLECTS
    time: float = 0.0
    block: float = 5700.0
    overlap: float = 600.0
    growth: int = LNS_GROWTH

    def __post_init__(self) -> None:
        if self.collects < 1:
            raise SolverError(f"lns collects must be >= 1, "
                              f"got {self.collects!r}")
        if self.time < 0 or self.block <= 0 or self.overlap < 0:
            raise SolverError("lns time and overlap must be >= 0 s, "
                              "block > 0 s")
        if not self.time:
            object.__setattr__(self, "time", _window_time(self.formulation))


@dataclass(frozen=True)
class FixingOptions:
    """Settings of Lagrangian fixing (``method="lagrangian-fixing"``).

    Parameters
    ----------
    iterations
        Subgradient steps for the first multipliers.
    multipliers
        ``"subgradient"`` (from the trivial bound) or ``"lp"`` (the flow
        LP's target duals, then subgradient).
    level_collects
        The first level MILP above the incumbent holds at most this many
        collects (doubling after each proven level).
    collects
        Largest reduced MILP; with more survivors the incumbent is
        improved by LNS and the day fixed again.
    """

    iterations: int = 200
    multipliers: str = "subgradient"
    level_collects: int = 8_000
    collects: int = FIX_MAX_COLLECTS


@dataclass(frozen=True)
class MilpOptions:
    """Every setting of one ``milp`` solve, resolved and checked.

    ``frontend`` and ``method`` are concrete (no ``""`` or ``"auto"``);
    ``lns`` holds the window defaults of that method. ``time_limit`` is
    the solve's limit, s (``inf``: none). ``engine`` solves the
    component MILPs: ``"highs"``, ``"cpsat"`` or ``"auto"`` (each by its
    traits); ``window_engine`` (concrete) the windows of the
    decompositions and target moves (``auto``: by method,
    :data:`AUTO_WINDOW_ENGINE`). The ``cpsat`` front end makes both
    ``"cpsat"``. ``max_per_target``, ``cvar_alpha`` and ``risk_weight``
    are the backup and risk settings; :attr:`robust` says whether the
    day goes to the capture MILPs (:mod:`.methods.robust`),
    :attr:`capture_split` whether they are one per conflict component, and
    :attr:`risk_split` whether a risk objective runs by scenario subsets
    (:mod:`.methods.risk`).
    """

    formulation: str = "clique"
    objective: str = "expected"
    frontend: str = "highs"
    method: str = "direct"
    components: bool = True
    warm_start: bool = True
    polish_kicks: int = 200
    export: str = ""
    bound: str = "lagrangian"
    time_limit: float = math.inf
    engine: str = "highs"
    window_engine: str = "highs"
    lns: LnsOptions = field(default_factory=LnsOptions)
    fixing: FixingOptions = field(default_factory=FixingOptions)
    highs: HighsSettings = field(default_factory=HighsSettings)
    max_per_target: int = 1
    cvar_alpha: float = 0.1
    risk_weight: float = 1.0
    risk_rounds: str = "on"

    @property
    def robust(self) -> bool:
        """Backups or a risk objective: no weight per collect says what a
        plan is worth, so the day is solved by capture MILPs
        (:mod:`.methods.robust`)."""
        return self.max_per_target > 1 or self.objective in (
            "cvar", "mean-risk")

    @property
    def capture_split(self) -> bool:
        """The scenario mean with backups, on a front end that solves
        components: one capture MILP per conflict component."""
        return (self.max_per_target > 1
                and self.objective in ("expected", "scenario")
                and self.frontend in ("highs", "cpsat") and self.components)

    @property
    def risk_split(self) -> bool:
        """A risk objective on a front end that solves components: rounds
        of scenario subsets, one capture MILP per conflict component each
        (:mod:`.methods.risk`; the risk objectives couple the components
        only through the scenario totals)."""
        return (self.objective in ("cvar", "mean-risk")
                and self.frontend in ("highs", "cpsat") and self.components)

    def __post_init__(self) -> None:
        if self.max_per_target > 1 and self.objective == "nominal":
            raise SolverError(
                "max_collects_per_target > 1 needs a scenario objective "
                "(expected, scenario, cvar or mean-risk): on the nominal "
                "trajectory a backup adds nothing")
        if self.method not in METHODS[1:]:
            raise SolverError(f"method must be one of {METHODS[1:]}, "
                              f"got {self.method!r}")
        if self.method != "direct" and self.frontend != "highs":
            raise SolverError(
                f"method {self.method!r} needs frontend 'highs', got "
                f"{self.frontend!r}")
        if self.engine not in ENGINES:
            raise SolverError(f"engine must be one of {ENGINES}, "
                              f"got {self.engine!r}")
        if self.window_engine not in ENGINES[1:]:
            raise SolverError(f"window engine must be one of "
                              f"{ENGINES[1:]}, got {self.window_engine!r}")

    @classmethod
    def from_params(
        cls, params: SolveParams, default_frontend: str = "highs",
        num_collects: int = 0,
    ) -> MilpOptions:
        """The options of ``params`` (already converted by the option
        table), for a day of ``num_collects`` collects.

        Raises
        ------
        SolverError
            A method other than direct with a front end other than highs.
        """
        o = params.options
        frontend = o["frontend"] or default_frontend
        method = o["method"]
        robust = o.get("max_collects_per_target", 1) > 1 or o[
            "objective"] in ("cvar", "mean-risk")
        if robust:
            # capture MILPs (methods.robust), whatever the method
            method = "direct"
        elif method == "auto":
            method = auto_method(frontend, num_collects)
        engine = "cpsat" if frontend == "cpsat" else o.get("engine", "highs")
        window_engine = (AUTO_WINDOW_ENGINE.get(method, "highs")
                         if engine == "auto" else engine)
        if method == "lagrangian-fixing":
            # small neighbourhoods: pair or clique rows solve fast there
            default = ("clique" if o["formulation"] in ("clique", "strong")
                       else "pairwise")
        else:
            # CP-SAT solves flow windows poorly (docs/cpsat.md)
            default = "clique" if window_engine == "cpsat" else "flow"
        lns = LnsOptions(
            formulation=o["lns_formulation"] or default,
            collects=o["lns_collects"], time=o["lns_time"],
            block=o["block"], overlap=o["overlap"])
        fixing = FixingOptions(
            iterations=o["fix_iterations"],
            multipliers=o["fix_multipliers"],
            level_collects=o["fix_level_collects"],
            collects=o["fix_collects"])
        highs = HighsSettings(
            gap=params.gap, threads=params.threads, seed=params.seed,
            verbose=params.verbose, presolve=o["presolve"])
        return cls(
            engine=engine, window_engine=window_engine,
            formulation=o["formulation"], objective=o["objective"],
            frontend=frontend, method=method, components=o["components"],
            warm_start=o["warm_start"], polish_kicks=o["polish_kicks"],
            export=o["export"], bound=o["bound"],
            time_limit=params.time_limit, lns=lns, fixing=fixing,
            highs=highs,
            max_per_target=o.get("max_collects_per_target", 1),
            cvar_alpha=o.get("cvar_alpha", 0.1),
            risk_rounds=o.get("risk_rounds", "on"),
            risk_weight=o.get("risk_weight", 1.0))
