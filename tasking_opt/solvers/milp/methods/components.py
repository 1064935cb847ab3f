"""Exact split of a day into independent conflict components.

Two collects of different targets *conflict* when neither may follow the
other (:func:`~..formulations.conflicts.conflict_pairs`). Join two targets when any of
their collects conflict: the connected components of that target graph are
independent subproblems. A plan is feasible iff it has at most one collect
per target and no conflicting pair (the pairwise model is exact), so the
union of feasible plans of different components is feasible, and the
optimum of the day is the sum of the components' optima. Every bound adds
up the same way.

With backups (several collects of one target, one per window) the
scenario-mean objective splits the same way: a target's reward counts
once per scenario, and every collect of a target is in the target's
component, so the day's value is the sum of the components' values
(:class:`CaptureValue`; the risk objectives couple the components through
the scenario totals and do not split).

Engine-made days split into a few big components, many lone targets and
small groups, and the components' MILPs are proven much faster than one
MILP over the whole day; days of uniformly random targets are often one
component.
"""

from __future__ import annotations

import math
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from ....instance import Instance
from ....plan import Plan
from ...base import SolutionStatus, Termination, Timer
from ...paths.capture import capture_dual
from ..backends.highs import EXIT_S
from ..backends.select import pick_engine, solve_model
from ..formulations.build import Built, build
from ..formulations.conflicts import conflict_pairs
from ..options import HighsSettings

__all__ = [
    "BATCH_COLLECTS", "CaptureValue", "ComponentOutcome",
    "ComponentSettings", "LinearValue", "PartValue", "Split",
    "solve_components", "target_components", "unfit_targets",
]

#: Clique-model nonzeros per conflict pair, to size a model before
#: building it.
NONZEROS_PER_PAIR = 1.6
#: A component that ran out of time runs again only with this many times
#: the time of its last run (HiGHS starts again from its root: with less
#: it ends where the last run did).
RERUN_FACTOR = 2.0
#: With backups, lone targets of several windows are modelled together,
#: this many collects a model at most (their blocks are independent, and
#: one model saves a build and a HiGHS start per target).
BATCH_COLLECTS = 2_000


class Split(NamedTuple):
    """The day's conflict components (:func:`target_components`)."""

    #: number of components
    count: int
    #: ``(num_targets,)`` component of every target
    label: NDArray[np.int64]
    #: ``(count,)`` conflict pairs inside each component
    pairs: NDArray[np.int64]


def target_components(instance: Instance,
                      deadline: float | None = None) -> Split:
    """Connected components of the target conflict graph.

    ``deadline`` (:func:`time.monotonic`) is passed to
    :func:`~..formulations.conflicts.conflict_pairs`, which raises
    :class:`~..formulations.conflicts.OutOfTime` past it.

    Returns
    -------
    count, label, pairs
        Number of components, ``(num_targets,)`` component of every
        target (a target without collects is a component of its own) and
        ``(count,)`` conflict pairs inside each component (what its model's
        size grows with).

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> n, lab, pairs = target_components(chain_instance(3))
    >>> int(n), lab.tolist(), pairs.tolist()   # no conflict at all
    (3, [0, 1, 2], [0, 0, 0])
    """
    c = instance.collects
    pairs = conflict_pairs(instance, deadline=deadline)
    nt = instance.num_targets
    ta = c.target[pairs[:, 0]].astype(np.int64)
    tb = c.target[pairs[:, 1]].astype(np.int64)
    graph = coo_matrix((np.ones(ta.shape[0], dtype=np.int8), (ta, tb)),
                       shape=(nt, nt))
    n, label = connected_components(graph, directed=False)
    label = label.astype(np.int64)
    return Split(int(n), label, np.bincount(label[ta], minlength=n))


def unfit_targets(
    instance: Instance, label: NDArray[np.int64], n: int,
    pairs: NDArray[np.int64], s_per_nonzero: float, budget: float,
) -> NDArray[np.bool_] | None:
    """Targets of the components whose MILP cannot fit in ``budget`` s.

    A component needs ``s_per_nonzero`` x its estimated nonzeros
    (:data:`NONZEROS_PER_PAIR` a conflict pair, one a collect). None when
    every component fits. The warm start's polish works on these only:
    the others go to HiGHS, which starts them cold.
    """
    collects = np.bincount(label[instance.collects.target], minlength=n)
    need = s_per_nonzero * (NONZEROS_PER_PAIR * pairs + collects)
    big = need > budget
    if not big.any():
        return None
    return big[label]


#: Share of the time left for the relaxation bounds of the components no
#: MILP root fits (:meth:`_Runner.dual_bounds`).
DUAL_SHARE = 0.15


class PartValue:
    """What the collects of one component are worth: a plan's value, each
    collect's value alone, and a cap no plan of them exceeds."""

    #: collects a plan may hold of one target (one per window)
    max_per_target: int = 1
    #: whether :meth:`dual_bound` has a relaxation to run
    has_dual: bool = False

    def value(self, collects: NDArray[np.int64]) -> float:
        """The objective of the plan ``collects``."""
        raise NotImplementedError

    def alone(self, idx: NDArray[np.int64]) -> NDArray[np.float64]:
        """``(len(idx),)`` the value of each collect as a plan alone."""
        raise NotImplementedError

    def cap(self, idx: NDArray[np.int64]) -> float:
        """No plan of the collects ``idx`` is worth more."""
        raise NotImplementedError

    def dual_bound(self, idx: NDArray[np.int64], lower: float,
                   time_limit: float) -> float:
        """A relaxation's bound of the collects ``idx`` in ``time_limit``
        s, aimed at ``lower`` (``inf``: none, the cap stands)."""
        return math.inf


class LinearValue(PartValue):
    """A weight per collect (the objectives with one collect per target):
    a plan is worth its collects' weights, a component at most every
    target at its best collect."""

    def __init__(self, weights: NDArray[np.float64],
                 target: NDArray[np.int64], num_targets: int) -> None:
        self.w = np.asarray(weights, dtype=np.float64)
        self.target = target
        self.num_targets = num_targets

    def value(self, collects: NDArray[np.int64]) -> float:
        return float(self.w[collects].sum())

    def alone(self, idx: NDArray[np.int64]) -> NDArray[np.float64]:
        return self.w[idx]

    def cap(self, idx: NDArray[np.int64]) -> float:
        best = np.zeros(self.num_targets)
        np.maximum.at(best, self.target[idx], self.w[idx])
        return float(best.sum())


class CaptureValue(PartValue):
    """The scenario mean with backups: a target earns its reward in each
    planning scenario where one of its planned collects is feasible (the
    scorer's expected reward); a component earns at most every target
    captured wherever one of its collects is feasible."""

    def __init__(self, instance: Instance, max_per_target: int) -> None:
        self.instance = instance
        self.max_per_target = max_per_target
        self.target = instance.collects.target.astype(np.int64)
        self.reward = np.asarray(instance.targets.reward, dtype=np.float64)

    def _captured(self, collects: NDArray[np.int64]) -> float:
        """Reward x share of scenarios captured, summed over the targets
        of ``collects`` (any feasible collect of a target captures it)."""
        c = np.asarray(collects, dtype=np.int64)
        if c.size == 0:
            return 0.0
        ts, row = np.unique(self.target[c], return_inverse=True)
        hit = np.zeros((ts.shape[0], self.instance.num_scenarios), bool)
        np.logical_or.at(hit, row, self.instance.feasible[c])
        return float(self.reward[ts] @ hit.mean(axis=1))

    def value(self, collects: NDArray[np.int64]) -> float:
        return self._captured(collects)

    def alone(self, idx: NDArray[np.int64]) -> NDArray[np.float64]:
        return self.reward[self.target[idx]] * self.instance.p[idx]

    def cap(self, idx: NDArray[np.int64]) -> float:
        return self._captured(idx)

    has_dual = True

    def dual_bound(self, idx: NDArray[np.int64], lower: float,
                   time_limit: float) -> float:
        """The capture model's Lagrangian bound
        (:func:`~...paths.capture.capture_dual`); only for one collect per
        window, as its no-return paths assume (always so for backups)."""
        return capture_dual(self.instance, idx, lower, time_limit).bound


@dataclass
class ComponentOutcome:
    """The union of the components' plans and their summed bound."""

    plan: Plan
    termination: Termination
    status: SolutionStatus
    bound: float
    details: dict[str, Any] = field(default_factory=dict)
    #: ``(num_targets,)`` targets of the components not proven optimal
    open_targets: NDArray[np.bool_] | None = None


def _component_order(
    label: NDArray[np.int64], tgt: NDArray[np.int64], n: int
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Collects grouped by component, smallest component first."""
    clab = label[tgt]
    size = np.bincount(clab, minlength=n)
    order = np.lexsort((np.arange(clab.shape[0]), clab))
    ptr = np.concatenate([[0], np.cumsum(size)])
    comps = np.flatnonzero(size > 0)
    comps = comps[np.argsort(size[comps], kind="stable")]
    return order, ptr, comps


@dataclass
class _Part:
    """One component with more than one target, and where it stands."""

    idx: NDArray[np.int64]  # its collects, sorted
    targets: int
    pairs: int  # conflict pairs inside it
    trivial: float  # its value's cap (every target at its best)
    plan: NDArray[np.int64]  # its part of the best plan
    value: float
    bound: float
    optimal: bool = False
    final: bool = False  # no more runs (proven, within the gap, or spent)
    within_gap: bool = False  # HiGHS stopped at the relative gap
    failed: bool = False  # HiGHS ended twice in an unknown state or error
    built: Built | None = None
    runs: list[dict[str, Any]] = field(default_factory=list)

    def engine(self, choice: str) -> str:
        """The engine of its MILPs under ``choice``."""
        return pick_engine(choice, int(self.idx.shape[0]), self.pairs)

    def seconds(self) -> list[float]:
        """Durations of its HiGHS runs so far (skips left out)."""
        return [r["seconds"] for r in self.runs if "seconds" in r]

    def skip(self, nonzeros: float) -> None:
        """Log a turn without HiGHS: no time for its root."""
        self.runs.append({"targets": self.targets, "nonzeros": int(nonzeros),
                          "start": round(self.value, 6),
                          "termination": "skipped"})



@dataclass(frozen=True)
class ComponentSettings:
    """How :func:`solve_components` runs the component MILPs.

    Parameters
    ----------
    formulation, objective
        As for :func:`~..formulations.build.build`.
    highs
        Gap, threads, seed, verbosity and presolve of the MILPs. With
        ``threads`` >= 2 the components that fit run side by side, one
        HiGHS thread each.
    root_s_per_nonzero
        Seconds a nonzero needs for HiGHS's root and first heuristics; a
        component whose share of the time is shorter is not built.
    cold_first
        Start each component's first run without its warm-start part
        (the part stays the floor); False hands it to HiGHS.
    reserve
        Seconds of the clock kept back from the MILPs (for the caller's
        moves after them).
    engine
        ``"highs"``, ``"cpsat"`` or ``"auto"`` (each component by its size
        and conflict density, :func:`~..backends.select.pick_engine`). A
        CP-SAT component runs alone with every thread as a search worker.
    max_per_target
        Collects a plan may hold of one target (backups above 1: the
        capture model of ``objective``).
    """

    formulation: str
    objective: str
    highs: HighsSettings
    root_s_per_nonzero: float
    cold_first: bool = True
    reserve: float = 0.0
    engine: str = "highs"
    max_per_target: int = 1


def _solve_part(
    part: _Part, instance: Instance, settings: ComponentSettings,
    worth: PartValue, budget: float, warm: bool,
    threads: int | None,
) -> None:
    """One HiGHS run on ``part`` within ``budget`` s (updates it)."""
    t0 = time.monotonic()
    root = settings.root_s_per_nonzero
    est = NONZEROS_PER_PAIR * part.pairs + part.idx.shape[0]
    if part.built is None and warm and budget < root * est:
        part.skip(est)
        return
    if part.built is None:
        part.built = build(instance, settings.formulation,
                           settings.objective, part.idx,
                           max_per_target=settings.max_per_target)
    b = part.built
    nnz = int(b.model.matrix().nnz)
    budget -= time.monotonic() - t0
    if warm and budget < root * nnz:
        # no time for its root: it keeps its warm-start part
        part.skip(nnz)
        return
    # the first run starts cold: HiGHS's own feasibility jump and sub-MIP
    # do better from nothing than from the ejection search's plan, which
    # stays the floor
    start = (b.warm_start(Plan.from_indices(
                 part.plan, instance.chain_start,
                 max_collects_per_target=settings.max_per_target))
             if part.plan.size and (part.seconds()
                                    or not settings.cold_first)
             else None)
    engine = part.engine(settings.engine)
    run: dict[str, Any] = {"targets": part.targets, "nonzeros": nnz,
                           "start": round(part.value, 6), "engine": engine}
    part.runs.append(run)
    highs = replace(settings.highs, threads=threads)
    out = solve_model(engine, b.model, highs, max(budget, 0.01), start)
    if out.values is not None:
        got = b.plan(out.values).collects
        value = worth.value(got)
        if value > part.value:
            part.plan, part.value = got, value
    if out.bound is not None and math.isfinite(out.bound) and (
            out.bound >= part.value - 1e-9 * max(1.0, abs(part.value))):
        # a bound below a plan the part holds is no bound (HiGHS's dual
        # bound of a run that ended in an unknown state can be 0)
        part.bound = min(part.bound, float(out.bound))
    part.optimal = out.termination == Termination.OPTIMAL or (
        part.bound - part.value <= 1e-9 * max(1.0, part.bound))
    part.within_gap = out.termination == Termination.GAP
    # a run that ended in an unknown state or an error proves nothing; one
    # more from the part's best plan may, a second such end stops the part
    failed = sum(r.get("termination") in ("unknown", "error")
                 for r in part.runs) + (out.termination in (
                     Termination.UNKNOWN, Termination.ERROR))
    part.failed = not part.optimal and failed >= 2
    part.final = part.optimal or part.within_gap or part.failed
    if part.final:
        part.built = None  # its model is not needed again
    run.update({"termination": out.termination.value,
                "objective": round(part.value, 6),
                "bound": round(part.bound, 6),
                "seconds": round(time.monotonic() - t0, 3)})


def _parts(
    instance: Instance, split: Split, worth: PartValue,
    init: Plan | None,
) -> tuple[list[_Part], list[int], int]:
    """The components of several targets (smallest first, each with its
    part of ``init``), the best collect of each lone target, and the
    number of components.

    With backups a lone target of several windows may take one collect
    in each: those targets are modelled together, in batches of at most
    :data:`BATCH_COLLECTS` collects, after the components."""
    tgt = instance.collects.target.astype(np.int64)
    order, ptr, comps = _component_order(split.label, tgt, split.count)
    in_init = np.zeros(instance.num_collects, dtype=bool)
    if init is not None:
        in_init[np.asarray(init.collects, dtype=np.int64)] = True
    win = instance.collects.window
    lone: list[int] = []
    parts: list[_Part] = []
    batch: list[NDArray[np.int64]] = []

    def add(idx: NDArray[np.int64], pairs: int) -> None:
        mine = idx[in_init[idx]]
        cap = worth.cap(idx)
        parts.append(_Part(idx, int(np.unique(tgt[idx]).shape[0]), pairs,
                           cap, mine, worth.value(mine), cap))

    for k in comps:
        idx = np.sort(order[ptr[k]:ptr[k + 1]])
        if (tgt[idx] == tgt[idx[0]]).all():  # one target
            if worth.max_per_target > 1 and (win[idx] != win[idx[0]]).any():
                batch.append(idx)
                continue
            alone = worth.alone(idx)
            if alone.max() > 0:
                lone.append(int(idx[np.argmax(alone)]))
            continue
        add(idx, int(split.pairs[k]))
    for group in _batches(batch):
        add(group, 0)
    parts.sort(key=lambda p: p.idx.shape[0])  # smallest first (stable)
    for p in parts:
        # a part at its trivial bound needs no model
        p.optimal = p.final = (
            p.value >= p.trivial - 1e-9 * max(1.0, p.trivial))
    return parts, lone, len(comps)


def _batches(
    pieces: list[NDArray[np.int64]],
) -> list[NDArray[np.int64]]:
    """``pieces`` (sorted collect indices each) joined in order into
    groups of at most :data:`BATCH_COLLECTS` collects (a bigger piece
    alone), each sorted."""
    out: list[NDArray[np.int64]] = []
    cur: list[NDArray[np.int64]] = []
    size = 0
    for idx in pieces:
        if cur and size + idx.shape[0] > BATCH_COLLECTS:
            out.append(np.sort(np.concatenate(cur)))
            cur, size = [], 0
        cur.append(idx)
        size += idx.shape[0]
    if cur:
        out.append(np.sort(np.concatenate(cur)))
    return out


@dataclass
class _Runner:
    """The component MILPs of one solve and the clock they share."""

    instance: Instance
    parts: list[_Part]
    worth: PartValue
    settings: ComponentSettings
    timer: Timer
    warm: bool  # a warm start: parts that do not fit keep theirs

    def __post_init__(self) -> None:
        # time shares follow the model sizes (HiGHS's root and feasibility
        # jump grow with the nonzeros)
        self.sizes = np.array([NONZEROS_PER_PAIR * p.pairs + p.idx.shape[0]
                               for p in self.parts], dtype=float)
        self.need = self.settings.root_s_per_nonzero * self.sizes
        # highspy releases the GIL: one HiGHS thread per component
        self.workers = max(1, int(self.settings.highs.threads or 1))

    def remaining(self) -> float:
        return self.timer.remaining - self.settings.reserve

    def dual_bounds(self) -> list[dict[str, Any]]:
        """Relaxation bounds (:meth:`PartValue.dual_bound`) for the parts
        whose MILP roots do not fit in the time left after the smaller
        parts': :data:`DUAL_SHARE` of that time, shared by size, before
        any MILP runs. Where a part's MILP never runs its cap is all it
        has otherwise. One row per part bounded."""
        left = self.remaining()
        if not (self.worth.has_dual and math.isfinite(left) and left > 0):
            return []
        open_ = [j for j, p in enumerate(self.parts) if not p.optimal]
        unfit = [self.parts[j] for j, need in zip(
            open_, np.cumsum(self.need[open_]), strict=True) if need > left]
        if not unfit:
            return []
        budget = DUAL_SHARE * left
        total = float(sum(p.idx.shape[0] for p in unfit))
        rows = []
        for p in unfit:
            t0 = time.monotonic()
            got = self.worth.dual_bound(p.idx, p.value,
                                        budget * p.idx.shape[0] / total)
            rows.append({"targets": p.targets,
                         "collects": int(p.idx.shape[0]),
                         "cap": round(p.bound, 6), "bound": round(got, 6),
                         "seconds": round(time.monotonic() - t0, 3)})
            p.bound = min(p.bound, got)
        return rows

    def run(self, j: int, budget: float, threads: int | None) -> bool:
        """One HiGHS run of part ``j``; whether it ran (not skipped)."""
        p = self.parts[j]
        last = p.seconds()
        if last and budget < RERUN_FACTOR * last[-1]:
            p.final = True
            return False
        _solve_part(p, self.instance, self.settings, self.worth, budget,
                    self.warm, threads)
        return p.runs[-1]["termination"] != "skipped"

    def todo(self) -> list[int]:
        """The parts whose root fits, smallest first (one after the other
        their needs add up; side by side each runs on its own); the others
        wait, with a warm start, for time left over."""
        todo, cum = [], 0.0
        for j, p in enumerate(self.parts):
            if p.final:
                continue
            need = self.need[j] if self.workers > 1 else cum + self.need[j]
            if self.warm and need > self.remaining():
                p.skip(self.sizes[j])
                continue
            todo.append(j)
            cum += self.need[j]
        return todo

    def one_by_one(self, todo: list[int]) -> bool:
        """Run ``todo`` in turn: an equal split of the time left, at least
        a part's own need, the later parts' needs kept back (a small part
        that ends early gives time back)."""
        ran = False
        for pos, j in enumerate(todo):
            left = self.remaining()
            if left <= 2 * EXIT_S:
                break
            rest = todo[pos + 1:]
            budget = left if not rest else min(
                max(self.need[j], left / (len(rest) + 1)),
                left - float(self.need[rest].sum()))
            ran |= self.run(j, budget, self.settings.highs.threads)
        return ran

    def side_by_side(self, todo: list[int]) -> bool:
        """Run ``todo`` on the workers, each part with all the time left
        when a worker frees."""
        with ThreadPoolExecutor(min(self.workers, len(todo))) as pool:
            return any(pool.map(
                lambda j: self.run(j, self.remaining(), 1), todo))

    def run_all(self) -> None:
        """Passes over the parts until none is left or none ran: side by
        side where there are threads for it and every part goes to HiGHS,
        else one by one (a CP-SAT part gets every thread as a worker)."""
        while self.remaining() > 2 * EXIT_S:
            todo = self.todo()
            cpsat = any(self.parts[j].engine(self.settings.engine)
                        == "cpsat" for j in todo)
            if self.workers > 1 and len(todo) > 1 and not cpsat:
                ran = self.side_by_side(todo)
            else:
                ran = self.one_by_one(todo)
            if not ran:
                break  # every part left is too big for the time left


def solve_components(
    instance: Instance, split: Split,
    weights: NDArray[np.float64] | PartValue,
    init: Plan | None, settings: ComponentSettings, timer: Timer,
) -> ComponentOutcome:
    """One MILP per component with more than one target.

    A lone target takes its best collect; a component whose warm-start
    part already reaches its trivial bound (every target at its best
    collect) needs no model. The others get HiGHS, smallest first, as many
    as fit: a component needs ``settings.root_s_per_nonzero`` x its
    (estimated) nonzeros; with a warm start, the ones that do not fit in
    the time left keep their warm-start parts for now. What is left after
    a pass goes to the components not yet proven, from their best plans,
    when that is at least :data:`RERUN_FACTOR` times their last run.

    Parameters
    ----------
    instance
        The instance.
    split
        :func:`target_components`.
    weights
        ``(num_collects,)`` objective weight of each collect, or what
        the components' plans are worth (:class:`CaptureValue` with
        backups).
    init
        Warm-start plan of the whole day (or None).
    settings
        Model, HiGHS settings and time rules (:class:`ComponentSettings`).
    timer
        The solve's clock.

    Returns
    -------
    ComponentOutcome
        Optimal when every component is; the bound is the sum of the
        components' bounds.
    """
    worth = (weights if isinstance(weights, PartValue)
             else LinearValue(weights, instance.collects.target.astype(
                 np.int64), instance.num_targets))
    parts, lone, count = _parts(instance, split, worth, init)
    from_warm = sum(p.optimal for p in parts)
    runner = _Runner(instance, parts, worth, settings, timer,
                     init is not None)
    duals = runner.dual_bounds()
    runner.run_all()
    out = _outcome(instance, parts, lone, worth, count, from_warm)
    if duals:
        out.details["dual_bounds"] = duals
    return out


def _outcome(
    instance: Instance, parts: list[_Part], lone: list[int],
    worth: PartValue, count: int, from_warm: int,
) -> ComponentOutcome:
    """The union of the parts' plans, their summed bound, and details."""
    tgt = instance.collects.target.astype(np.int64)
    lone_idx = np.asarray(lone, dtype=np.int64)
    chosen = [lone_idx] + [p.plan for p in parts]
    plan = Plan.from_indices(np.concatenate(chosen), instance.chain_start,
                             max_collects_per_target=worth.max_per_target)
    all_optimal = all(p.optimal for p in parts)
    bound = float(worth.alone(lone_idx).sum()) + sum(p.bound for p in parts)
    within_gap = all(p.optimal or p.within_gap for p in parts)
    term = (Termination.OPTIMAL if all_optimal
            else Termination.GAP if within_gap
            else Termination.UNKNOWN if any(p.failed for p in parts)
            else Termination.TIME_LIMIT)
    status = (SolutionStatus.OPTIMAL if all_optimal
              else SolutionStatus.FEASIBLE)
    details = {
        "components": count,
        "largest_component_targets": max((p.targets for p in parts),
                                         default=1),
        "components_by_milp": sum(1 for p in parts if p.runs),
        "components_from_warm_start": from_warm,
        "components_skipped": sum(
            1 for p in parts if p.runs and not p.optimal
            and all(r["termination"] == "skipped" for r in p.runs)),
        "lone_targets": len(lone),
        "bound_source": "components",
        "component_runs": [r for p in parts for r in p.runs],
    }
    open_t = np.zeros(instance.num_targets, dtype=bool)
    for p in parts:
        if not p.optimal:
            open_t[tgt[p.idx]] = True
    return ComponentOutcome(plan, term, status, bound, details, open_t)
