"""Lagrangian variable fixing: prove that most collects cannot help.

Dualising the at-most-one-per-target rows with multipliers ``lam >= 0``
leaves a longest path over the transition DAG (an integral polytope), so

    L(lam) = sum_t lam_t + max_path sum_{c in path} (w_c - lam_t(c)) >= OPT.

The same relaxation bounds every plan that *uses* a given collect ``a``:
with ``f(a)`` the best modified value of a sequence ending at ``a`` and
``g(a)`` of one starting at ``a`` (both computed in one pass each,
:class:`~tasking_opt.solvers.paths.values.PathValues`),

    UB(a) = f(a) + g(a) - (w_a - lam_t(a)) + sum_t lam_t.

The modified weights are *not* clipped at 0: the network leaves out
transitions into a window of the collect's own target (no plan uses them),
so a relaxed path cannot always skip a collect, and clipping would weaken
``L``. If ``UB(a) <= T`` no plan worth more than ``T`` uses ``a``. Hence,
for the kept set ``K_T = {a : UB(a) > T}``,

    OPT <= max(T, OPT(K_T)),   and OPT = OPT(K_T) once OPT(K_T) >= T,

where ``OPT(K_T)`` is the MILP over ``K_T`` only (either formulation, on
the exact transitions restricted to ``K_T``). With ``T`` = the incumbent
value ``z`` this is reduced-cost fixing: every plan better than ``z`` lies
in ``K_z``, and the reduced MILP decides the instance. Levels ``T > z``
with a small ``K_T`` are solved first where they exist (each proven one
lowers the bound to ``T``). A better incumbent fixes more, so while
``K_z`` is too large, :func:`solve_lagrangian_fixing` improves the
incumbent by LNS over ``K_z`` (time windows, then target moves) and
re-fixes.

The multipliers come from projected subgradient steps with Polyak's rule
(target: the incumbent), every iterate's path repaired into a plan, or
from the target-row duals of the flow LP (:func:`lp_multipliers`).
The scenario objective has the expected objective's weights (one collect
per target, ``p`` the scenario mean), so the same bounds hold for it.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ....instance import Instance
from ....plan import Plan
from ...base import (
    SolutionStatus,
    Termination,
    Timer,
    collect_weights,
    run_on_own_thread,
)
from ...paths.lagrangian import ng_subgradient, subgradient
from ...paths.values import VALUE_TOL, PathValues, meets
from ..backends.highs import HighsOutcome, solve_highs
from ..formulations.build import build
from ..options import HighsSettings, MilpOptions
from .day import Day
from .lns import lns
from .target_moves import target_lns

__all__ = [
    "Fixed",
    "collect_upper_bounds",
    "fixing_threshold",
    "kept_at",
    "lp_multipliers",
    "solve_lagrangian_fixing",
    "subgradient",
]

log = logging.getLogger("tasking_opt")

#: A reduced MILP with more rows is not tried (HiGHS's presolve alone
#: would outlast the limit): LNS goes on instead.
MAX_ROWS = 1_000_000
#: With too many survivors for one MILP, the ng relaxation gets this share
#: of the time left (0: HiGHS's heuristics on the whole day instead) ...
NG_SHARE = 0.5
#: ... or, with NG_SHARE = 0, HiGHS gets this share on the whole day's
#: clique model (its feasibility jump finds good plans there), on days of
#: at most HARVEST_MAX_COLLECTS collects.
HARVEST_SHARE = 0.3
HARVEST_MAX_COLLECTS = 200_000
#: Subgradient share of the time limit for the first multipliers (fixing
#: is decided by the incumbent more than by the last digits of the bound,
#: and the exact MILP needs the time), and of the LP multipliers.
SUBGRADIENT_SHARE = 0.1
LP_SHARE = 0.4
#: Share of the time left for one LNS round (60 % of it for windows, the
#: rest for target moves), and for a level MILP.
ROUND_SHARE = 0.5
LEVEL_SHARE = 0.25
#: LNS rounds after which a stuck search gives up.
MAX_ROUNDS = 8
#: Seconds per collect the stages that call no clock take at the least
#: (a subgradient's first steps and repairs, the ng relaxation's, a
#: model's build): a stage is not started with less time left.
SUBGRADIENT_S_PER_COLLECT = 5e-5
NG_S_PER_COLLECT = 1e-4
BUILD_S_PER_COLLECT = 1e-4
#: ... and the collect bounds of one set of multipliers (a forward and a
#: backward pass: 22 s for the 736,373 collects of the benchmark fleet day
#: on a loaded 2-core machine).
VALUES_S_PER_COLLECT = 3e-5


def collect_upper_bounds(
    pv: PathValues,
    w: NDArray[np.float64],
    tgt: NDArray[np.int64],
    lam: NDArray[np.float64],
) -> tuple[NDArray[np.float64], float]:
    """``UB(a)`` for every collect, and ``L(lam)``.

    Parameters
    ----------
    pv, w, tgt
        As for :func:`subgradient`.
    lam
        ``(num_targets,)`` multipliers, ``>= 0``.

    Returns
    -------
    ub, bound
        ``ub[a]`` bounds the value of every plan that uses collect ``a``;
        ``bound`` bounds every plan.
    """
    wr = w - lam[tgt]
    f, g, val, _ = pv.values(wr)
    s = float(lam.sum())
    assert g is not None
    return f + g - wr + s, val + s


def fixing_threshold(
    ub: NDArray[np.float64], lower: float, max_collects: int, tol: float
) -> float:
    """Lowest level ``T >= lower`` whose kept set ``{ub > T}`` is small.

    Parameters
    ----------
    ub
        Collect upper bounds.
    lower
        The exact fixing level (incumbent value less the tolerance).
    max_collects
        Largest kept set wanted.
    tol
        Bounds closer than this are one tie group: on degenerate days
        (many collects of equal weight) thousands of bounds tie, and a cut
        through a tie would only follow rounding noise.

    Returns
    -------
    float
        ``lower`` if at most ``max_collects`` collects survive it; else
        the lowest level between two tie groups that keeps at most
        ``max_collects`` (at least the top group, even if larger).

    Examples
    --------
    >>> fixing_threshold(np.array([3.0, 2.0, 2.0, 1.0]), 0.5, 3, 1e-9)
    1.5
    """
    above = ub[ub > lower]
    if above.size <= max_collects:
        return lower
    u = np.sort(above)[::-1]
    brk = np.flatnonzero(u[:-1] - u[1:] > tol) + 1  # first of each group
    if brk.size == 0:
        return lower
    ok = np.flatnonzero(brk <= max_collects)
    j = int(ok[-1]) if ok.size else 0
    return float(u[brk[j]] + 0.5 * (u[brk[j] - 1] - u[brk[j]]))


def lp_multipliers(
    instance: Instance,
    time_limit: float,
    threads: int | None = None,
) -> NDArray[np.float64] | None:
    """Target-row duals of the flow LP (IPM, no crossover), or None.

    The flow LP is the Lagrangian dual over the path polytope, so its
    target-row duals minimise ``L``: the best multipliers there are, where
    the LP solves in time (on dense days it does not, within minutes).
    Weights are reward x p (``expected``; the ``scenario`` objective has
    the same weights).
    """
    from ..backends.highs import load_model

    b = build(instance, "flow", "expected")
    h = load_model(b.model, relax=True)
    h.setOptionValue("solver", "ipm")
    h.setOptionValue("run_crossover", "off")
    h.setOptionValue("time_limit", max(float(time_limit), 0.5))
    if threads is not None:
        h.setOptionValue("threads", int(threads))
    run_on_own_thread(h)
    import highspy

    if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
        return None
    rows = next(r for r in b.model.rows if r.name == "one_per_target")
    dual = np.asarray(h.getSolution().row_dual)[
        rows.offset: rows.offset + rows.size
    ]
    t, cnt = np.unique(b.ls.target, return_counts=True)
    lam = np.zeros(instance.num_targets)
    # a maximisation's <= rows have duals of one sign; HiGHS reports them
    # as the objective's sensitivity, so take the magnitude
    lam[t[cnt > 1]] = np.maximum(dual, 0.0)
    return lam



def _harvest(
    instance: Instance, kind: str, highs: HighsSettings, time_limit: float,
) -> tuple[NDArray[np.int64] | None, float | None]:
    """Best plan HiGHS finds on the whole day's clique model in time, and
    its bound (None without one). No warm start: feasibility jump does
    better from scratch, and the caller keeps the better plan."""
    b = build(instance, "clique", kind)
    out = solve_highs(b.model, time_limit=max(time_limit, 0.5),
                      **highs.kwargs())
    hb = out.bound if out.termination != Termination.OPTIMAL else out.objective
    if out.values is None:
        return None, hb
    return b.plan(out.values).collects, hb


@dataclass
class Fixed:
    """Outcome of :func:`solve_lagrangian_fixing`."""

    plan: Plan
    termination: Termination
    status: SolutionStatus
    bound: float
    details: dict[str, Any] = field(default_factory=dict)


def kept_at(ub: NDArray, inc: float, tol: float, plan: NDArray) -> NDArray:
    """Exact fixing at the incumbent: survivors, incumbent included."""
    keep = ub > inc - tol
    keep[plan] = True  # a warm start for the reduced MILP, worth inc
    return keep


class _Fixing:
    """One lagrangian-fixing solve: its inputs and where it stands.

    ``plan``/``inc`` are the incumbent and its value, ``lam``/``ub`` the
    multipliers and the collect bounds they give, ``bound`` the best
    bound so far, ``keep`` the last survivors.
    """

    def __init__(self, instance: Instance, opts: MilpOptions,
                 init: Plan | None, timer: Timer) -> None:
        self.instance, self.opts, self.timer = instance, opts, timer
        self.kind = opts.objective
        self.w = collect_weights(instance, self.kind)
        self.tgt = instance.collects.target.astype(np.int64)
        self.limit = (opts.time_limit if math.isfinite(opts.time_limit)
                      else 600.0)
        self.plan = (np.zeros(0, dtype=np.int64) if init is None
                     else np.asarray(init.collects, dtype=np.int64))
        self.inc = float(self.w[self.plan].sum()) if self.plan.size else 0.0
        self.details: dict[str, Any] = {"start_value": self.inc}
        self.deadline = timer.deadline()  # of the solve: gap fills stop
        self.its = 0
        self.rounds = 0
        self.levels: list[dict[str, Any]] = []
        self.reduced: dict[str, Any] = {}
        self.cap = opts.fixing.collects
        self.level_cap = min(self.cap, opts.fixing.level_collects)
        self.levelling = True
        self.stopped = ""  # why the clock ended the search early

    @cached_property
    def pv(self) -> PathValues:
        """The whole day's path values, built where a stage first needs
        them (a run out of time needs none)."""
        pv = PathValues(self.instance)
        self.details["path_build_s"] = round(self.timer.elapsed, 3)
        return pv

    def proven_at_start(self) -> bool:
        """Whether the incumbent meets the trivial bound (every target at
        its best collect): then it is optimal, and no stage runs (the
        trivial multipliers, nothing fixed)."""
        from ...base import target_best

        trivial = float(target_best(self.tgt, self.w,
                                    self.instance.num_targets).sum())
        if not (self.plan.size and meets(self.inc, trivial)):
            return False
        self.no_multipliers()
        return True

    def fits(self, s_per_collect: float, collects: int,
             stage: str, stop: bool = True) -> bool:
        """Whether a stage that calls no clock fits in the time left
        (``s_per_collect`` x ``collects``, and half a second); if not,
        the search stops there (``stop``), or goes on without the stage
        (named in the details' ``skipped``)."""
        if not math.isfinite(self.opts.time_limit) or (
                self.timer.remaining >= s_per_collect * collects + 0.5):
            return True
        if stop:
            self.stopped = stage
        else:
            done = self.details.get("skipped")
            self.details["skipped"] = f"{done}, {stage}" if done else stage
        return False

    def no_multipliers(self) -> None:
        """No time for multipliers: the trivial bound (every target at
        its best collect), nothing fixed."""
        from ...base import target_best

        self.lam = np.zeros(self.instance.num_targets)
        self.bound = float(target_best(self.tgt, self.w,
                                       self.instance.num_targets).sum())
        self.tol = VALUE_TOL * max(1.0, abs(self.bound))
        self.keep = np.ones(self.instance.num_collects, dtype=bool)

    def take(self, plan: NDArray[np.int64], value: float,
             margin: float = 1e-9) -> bool:
        """Make ``plan`` the incumbent if it is worth more than ``margin``
        above it."""
        if value > self.inc + margin:
            self.plan, self.inc = plan, value
            return True
        return False

    def stage_deadline(self, seconds: float) -> float | None:
        """The :func:`time.monotonic` value ``seconds`` from now, capped
        by the solve's deadline: a stage's gap fills stop at the end of
        the time it was given, not at the end of the solve."""
        end = time.monotonic() + max(seconds, 0.0)
        return end if self.deadline is None else min(end, self.deadline)

    def set_multipliers(self, lam: NDArray[np.float64]) -> float:
        """Use ``lam``; returns the Lagrangian bound they give (``inf``
        where the time left cannot pay for the collect bounds: the last
        ones are kept, any multipliers' bounds being valid, or none is
        fixed)."""
        self.lam = lam
        n = self.instance.num_collects
        if not self.fits(VALUES_S_PER_COLLECT, n, "collect bounds"):
            if not hasattr(self, "ub"):
                self.ub = np.full(n, np.inf)
            return math.inf
        self.ub, bound = collect_upper_bounds(self.pv, self.w, self.tgt, lam)
        return bound

    def kept(self) -> NDArray[np.bool_]:
        self.keep = kept_at(self.ub, self.inc, self.tol, self.plan)
        return self.keep

    def first_multipliers(self) -> None:
        """Multipliers by subgradient (from the flow LP's duals with
        ``multipliers="lp"``), the bound and the first survivors."""
        fx, inst = self.opts.fixing, self.instance
        n = inst.num_collects
        lam0 = None
        if fx.multipliers == "lp" and self.fits(BUILD_S_PER_COLLECT, n,
                                                "lp multipliers"):
            lam0 = lp_multipliers(inst, min(LP_SHARE * self.limit,
                                            self.timer.remaining),
                                  self.opts.highs.threads)
            self.details["lp_multipliers"] = lam0 is not None
            self.details["lp_s"] = round(self.timer.elapsed, 3)
        if not self.fits(SUBGRADIENT_S_PER_COLLECT, n, "multipliers"):
            self.no_multipliers()
            return
        budget = min(SUBGRADIENT_SHARE * self.limit, self.timer.remaining)
        mult = subgradient(
            self.pv, self.w, self.tgt, inst.num_targets, self.inc,
            iterations=int(fx.iterations), time_limit=budget, lam0=lam0,
            theta=1.0 if lam0 is None else 0.05, instance=inst,
            deadline=self.stage_deadline(budget),
        )
        self.its = mult.iterations
        self.take(mult.plan, mult.plan_value)
        self.bound = min(self.set_multipliers(mult.lam), mult.bound)
        self.tol = VALUE_TOL * max(1.0, abs(self.bound))
        self.kept()

    def too_many(self) -> None:
        """Too many survivors for one exact MILP: the ng relaxation from
        the converged multipliers (a tighter bound and, repaired, better
        plans), or HiGHS's heuristics on the whole day."""
        n = self.instance.num_collects
        # without the ng bound the LNS rounds, which read the clock, can
        # still use the time left
        if NG_SHARE > 0 and not self.fits(NG_S_PER_COLLECT, n, "ng",
                                          stop=False):
            return
        if NG_SHARE > 0:
            budget = NG_SHARE * self.timer.remaining
            ngm = ng_subgradient(self.instance, self.pv, self.w, self.lam,
                                 self.inc, budget,
                                 deadline=self.stage_deadline(budget))
            self.its += ngm.iterations
            self.details.update(ng_bound=ngm.bound,
                                ng_iterations=ngm.iterations,
                                ng_s=round(self.timer.elapsed, 3))
            if self.take(ngm.plan, ngm.plan_value):
                self.details["ng_value"] = self.inc
                self.kept()
            self.bound = min(self.bound, ngm.bound)
        elif n <= HARVEST_MAX_COLLECTS and self.fits(
                BUILD_S_PER_COLLECT, n, "harvest"):
            got, hb = _harvest(self.instance, self.kind, self.opts.highs,
                               HARVEST_SHARE * self.timer.remaining)
            self.details["harvest_s"] = round(self.timer.elapsed, 3)
            if got is not None and self.take(got, float(self.w[got].sum()),
                                             1e-12):
                self.details["harvest_value"] = self.inc
                self.kept()
            if hb is not None:  # HiGHS's bound holds for the whole day
                self.bound = min(self.bound, max(hb, self.inc))

    def reduced_milp(self, keep: NDArray[np.bool_], until: float,
                     ) -> tuple[HighsOutcome | None, int]:
        """MILP over ``keep`` (and the incumbent) until ``until`` s; None
        if it has more than :data:`MAX_ROWS` rows."""
        idx = np.flatnonzero(keep).astype(np.int64)
        if not self.fits(BUILD_S_PER_COLLECT, int(idx.size), "reduced MILP"):
            return None, int(idx.size)
        b = build(self.instance, self.opts.formulation, self.kind, idx)
        if b.model.num_rows > MAX_ROWS:
            return None, int(idx.size)
        # the build counts against the budget
        tl = min(until, self.opts.time_limit) - self.timer.elapsed
        out = solve_highs(
            b.model, time_limit=max(tl, 0.5),
            warm_start=b.warm_start(Plan(self.plan)),
            **self.opts.highs.kwargs())
        if out.values is not None:
            got = b.plan(out.values).collects
            self.take(got, float(self.w[got].sum()), 1e-12)
        return out, int(idx.size)

    def level(self, n_exact: int, left: float) -> bool:
        """Try a level ``T`` above the incumbent whose survivors ``K_T``
        are few: plans worth more than ``T`` use only ``K_T``, so a MILP
        over ``K_T`` proves the optimum (value ``>= T``) or ``OPT <= T``.
        Whether a level MILP ran (else levelling is over)."""
        if not (self.levelling and n_exact > self.level_cap):
            return False
        t = fixing_threshold(self.ub, self.inc - self.tol, self.level_cap,
                             10 * self.tol)
        lk = self.ub > t
        # only a small level is worth a MILP: on degenerate days the top
        # tie group alone can hold most collects
        if not (self.inc - self.tol < t and int(lk.sum()) <= self.level_cap):
            self.levelling = False
            return False
        lk[self.plan] = True
        out, k = self.reduced_milp(lk, self.timer.elapsed + LEVEL_SHARE * left)
        if self.stopped:
            return True
        if out is None:
            self.levelling = False
            return True  # the next turn decides at the incumbent
        rb = out.bound if out.bound is not None else math.inf
        if out.termination == Termination.OPTIMAL:
            rb = self.inc
        self.bound = min(self.bound, max(t + self.tol, rb))
        status = out.details["highs_status"]
        self.levels.append({"level": t, "collects": k,
                            "highs_status": status, "value": self.inc,
                            "bound": self.bound,
                            "at_s": round(self.timer.elapsed, 2)})
        log.info("lagrangian-fixing: level %.6g, %d collects, %s, value "
                 "%.6g, bound %.6g", t, k, status, self.inc, self.bound)
        # proven: go lower with twice the collects; not: decide the day at
        # the incumbent
        self.level_cap = min(self.cap, 2 * self.level_cap)
        self.levelling = out.termination == Termination.OPTIMAL
        return True

    def exact(self, keep: NDArray[np.bool_]) -> bool:
        """The MILP over the survivors: every plan worth more than the
        incumbent lies in them. Whether it ran (False: too many rows, LNS
        from here on)."""
        out, k = self.reduced_milp(keep, self.opts.time_limit)
        if self.stopped:
            return True
        if out is None:
            self.cap = 0
            self.details["reduced_too_big"] = k
            return False
        self.reduced = {"collects": k,
                        "highs_status": out.details.get("highs_status"),
                        "rows": out.details.get("rows"),
                        "cols": out.details.get("cols"),
                        "nodes": out.details.get("nodes"),
                        "at_s": round(self.timer.elapsed, 2)}
        # plans outside the survivors are worth <= inc; inside <= its bound
        rb = out.bound if out.bound is not None else math.inf
        if out.termination == Termination.OPTIMAL:
            rb = self.inc
        self.bound = min(self.bound, max(self.inc, rb))
        return True

    def lns_round(self, keep: NDArray[np.bool_], left: float) -> bool:
        """Improve the incumbent by LNS over the survivors (a better one
        fixes more); False when the search is stuck and should end."""
        self.rounds += 1
        lo, timer = self.opts.lns, self.timer
        day = Day(self.instance, self.kind, lo.formulation, self.opts.highs,
                  allowed=keep, engine=self.opts.window_engine)
        end = timer.elapsed + ROUND_SHARE * left
        new, _ = lns(day, self.plan, lo, timer,
                     timer.elapsed + 0.6 * ROUND_SHARE * left,
                     self.opts.highs.seed + self.rounds)
        # then move targets imaged below their best to a better pass
        new, moved = target_lns(day, new, timer, end)
        self.details["target_moves"] = (
            self.details.get("target_moves", 0) + moved)
        nv = float(self.w[new].sum())
        if nv <= self.inc + 1e-9 and self.rounds > 1:
            # stuck: target moves over wide regions with the time left
            new, moved = target_lns(day, new, timer, self.limit,
                                    sizes=(3000, 6000), sub_time=20.0)
            self.details["target_moves"] += moved
            if not self.take(new, float(self.w[new].sum())) and (
                    self.rounds >= MAX_ROUNDS or timer.remaining < 5.0):
                return False
        self.take(new, nv)
        return True

    def refine(self) -> None:
        """A few more subgradient steps aimed at the incumbent."""
        if not self.fits(SUBGRADIENT_S_PER_COLLECT,
                         self.instance.num_collects, "refine"):
            return
        budget = 0.1 * self.timer.remaining
        more = subgradient(
            self.pv, self.w, self.tgt, self.instance.num_targets, self.inc,
            iterations=max(20, self.its // 4), time_limit=budget,
            lam0=self.lam, theta=0.1, instance=self.instance,
            deadline=self.stage_deadline(budget),
        )
        self.its += more.iterations
        self.take(more.plan, more.plan_value)
        if more.bound < self.bound:
            self.bound = more.bound
            self.bound = min(self.bound, self.set_multipliers(more.lam))

    def search(self) -> None:
        """Levels, the exact MILP, or LNS rounds, until the gap closes."""
        while self.bound - self.inc > self.tol and not self.stopped:
            left = self.timer.remaining
            if left <= 0.5:
                break
            keep = self.kept()
            n_exact = int(keep.sum())
            if self.level(n_exact, left):
                continue
            if n_exact <= self.cap:
                if self.exact(keep):
                    break
                continue
            if not self.lns_round(keep, left):
                break
            self.refine()

    def result(self) -> Fixed:
        term, status = Termination.TIME_LIMIT, SolutionStatus.FEASIBLE
        bound = self.bound
        if bound - self.inc <= self.tol:
            # the gap is within rounding of the path values: proven
            term, status = Termination.OPTIMAL, SolutionStatus.OPTIMAL
            bound = self.inc
        elif bound - self.inc <= self.opts.highs.gap * max(abs(bound), 1e-9):
            term = Termination.GAP
        self.details.update(
            subgradient_iterations=self.its, lns_rounds=self.rounds,
            levels=self.levels, reduced=self.reduced,
            kept=int(self.keep.sum()), collects=self.instance.num_collects,
            value=self.inc,
        )
        if self.stopped:
            self.details["stopped_before"] = self.stopped
        return Fixed(Plan(self.plan), term, status, float(bound),
                     self.details)


def solve_lagrangian_fixing(
    instance: Instance, opts: MilpOptions, init: Plan | None, timer: Timer,
) -> Fixed:
    """Multipliers, fixing, and an exact MILP over the surviving collects.

    1. Multipliers by subgradient (a share of the budget), each path also
       repaired into a plan.
    2. Exact fixing at the incumbent ``z``: keep ``K = {a : UB(a) > z}``
       (less a rounding tolerance) and the incumbent's collects.
    3. If ``|K| <= fixing.collects``: the MILP over ``K`` (``formulation``),
       warm-started with the incumbent, with all the time left. Every plan
       worth more than ``z`` lies in ``K``, so its optimum is the
       instance's: ``OPTIMAL`` when HiGHS proves it; otherwise the bound
       is ``max(z, reduced bound)`` capped by ``L``.
    4. Else improve the incumbent by LNS over ``K`` only (``lns``
       options; a better ``z`` fixes more), a few more subgradient steps
       aimed at it, and repeat.

    Parameters
    ----------
    instance
        The instance.
    opts
        The options: ``objective``, ``formulation`` of the reduced MILP,
        ``fixing``, ``lns`` (the LNS rounds' windows) and ``highs``.
    init
        A feasible plan to start from (or None).
    timer
        The solve's clock.

    Returns
    -------
    Fixed
        Best plan; ``OPTIMAL`` only when it is proven; ``bound`` always
        valid.
    """
    fx = _Fixing(instance, opts, init, timer)
    if fx.proven_at_start():
        return fx.result()
    fx.first_multipliers()
    if int(fx.keep.sum()) > opts.fixing.collects and not fx.stopped:
        fx.too_many()
    fx.details["lagrangian_bound"] = fx.bound
    fx.details["multiplier_s"] = round(timer.elapsed, 3)
    fx.details["kept_first"] = int(fx.keep.sum())
    fx.search()
    return fx.result()
