"""One suite, every solver: feasibility, scoring, exactness, determinism.

Every registered solver (or those named with ``--solvers a,b``) runs on the
brute-force and small instances of the registry in tests/helpers.py. Its
plan must pass the shared scorer; a solver that claims optimality must match
brute-force enumeration; a bound must never be below the true optimum; and
the same seed must give the same plan. On the dense days where solvers
once returned less (``FLOOR``), every plan is at least the solver's warm
start, and a run cut by its limit at least the greedy plan. On tiny fleets
(``FLEET``) each plan is one sequence per satellite, and optimal claims
are checked against a brute force over per-satellite sequences.
"""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.agility import physical_may_follow
from tasking_opt.evaluate import is_feasible, score
from tasking_opt.plan import Plan
from tasking_opt.solvers import get_solver, solve, solver_names
from tasking_opt.solvers.base import SolutionStatus, Termination, objective_of
from tasking_opt.solvers.heuristics.greedy import greedy_plan
from tasking_opt.solvers.heuristics.warm_start import heuristic_plan

from ..helpers import (
    BRUTE_FORCE,
    FLEET,
    FLOOR,
    SMALL,
    instance,
    names,
    params,
)


def _cases() -> list[tuple[str, dict]]:
    out = []
    for name in solver_names():
        opts = get_solver(name).options
        obj = opts.get("objective")
        if obj is not None and obj.choices:
            out += [(name, {"objective": c}) for c in obj.choices]
        else:
            out.append((name, {}))
        form = opts.get("formulation")
        if form is not None and form.choices:
            # every constraint set too (the default one ran above)
            out += [(name, {"formulation": f}) for f in form.choices
                    if f != form.default]
        out += _backup_cases(name, opts)
    return out


def _backup_cases(name: str, opts) -> list[tuple[str, dict]]:
    """Backups (two collects of a target) for every solver that plans
    them, with its scenario objective or rule, and CVaR where offered."""
    m = opts.get("max_collects_per_target")
    if m is None or m.choices == (1,):
        return []
    base = {"max_collects_per_target": 2}
    for key in ("objective", "rule"):
        o = opts.get(key)
        if o is not None and "scenario" in (o.choices or ()):
            base[key] = "scenario"
    out = [(name, base)]
    obj = opts.get("objective")
    if obj is not None and "cvar" in (obj.choices or ()):
        out.append((name, {**base, "objective": "cvar"}))
        if name == "milp":
            # the blend and the other constraint sets once (the milp
            # variants share this code; tests/solvers/milp/test_robust.py
            # runs every front end)
            form = opts["formulation"]
            out.append((name, {**base, "objective": "mean-risk"}))
            out += [(name, {**base, "objective": "cvar", "formulation": f})
                    for f in ("pairwise", "flow") if f in form.choices]
    return out


def pytest_generate_tests(metafunc):
    for fixture, make in (("case", _cases), ("default_case", _defaults),
                          ("robust_case", _robust_defaults)):
        if fixture not in metafunc.fixturenames:
            continue
        chosen = metafunc.config.getoption("--solvers")
        cases = make()
        if chosen:
            keep = set(chosen.split(","))
            cases = [c for c in cases if c[0] in keep]
        metafunc.parametrize(
            fixture, cases,
            ids=[n + "".join(f"-{v}" for v in o.values()) for n, o in cases],
        )


def _defaults() -> list[tuple[str, dict]]:
    """Every solver once, with its default options."""
    return [(name, {}) for name in solver_names()]


def _robust_defaults() -> list[tuple[str, dict]]:
    """Every solver that plans backups once with them (two collects per
    target), with its scenario objective or rule, and CVaR where offered
    (issue 26's table)."""
    out = []
    for name in solver_names():
        cases = _backup_cases(name, get_solver(name).options)
        out += [c for c in cases
                if set(c[1]) <= {"max_collects_per_target", "objective",
                                 "rule"}][:2]
    return out


_BEST: dict[tuple[str, str, int], float] = {}
#: Largest brute-force day for plans with backups (the enumeration of
#: two collects per target took 7-20 s on 35 collects and about 400 s on
#: 49): the days of at most 30 collects check backups against it, which
#: keeps the suite short (tests/solvers/milp/test_robust.py checks more
#: days of backups with -m slow)
BACKUP_BRUTE_FORCE_MAX = 30


def brute_force_optimum(inst, kind: str, m: int = 1) -> float:
    """Best objective over every feasible plan with at most ``m`` collects
    per target, one per window (DFS over successors)."""
    key = (inst.fingerprint, kind, m)
    if key not in _BEST:
        _BEST[key] = _brute_force(inst, kind, m)
    return _BEST[key]


def _brute_force(inst, kind: str, m: int) -> float:
    c = inst.collects
    best = 0.0

    def value(plan):
        return objective_of(
            score(Plan(plan, max_collects_per_target=m), inst), kind)

    def dfs(plan, cand, count, windows):
        nonlocal best
        best = max(best, value(plan)) if plan else best
        for b in cand:
            t, w = int(c.target[b]), int(c.window[b])
            if count.get(t, 0) >= m or w in windows:
                continue
            dfs([*plan, int(b)], inst.successors(int(b)),
                {**count, t: count.get(t, 0) + 1}, windows | {w})

    dfs([], np.arange(inst.num_collects), {}, frozenset())
    return best


def _solve(inst, case, **kw):
    name, opts = case
    return solve(inst, solver=name, time_limit=60.0, threads=1, seed=0,
                 **opts, **kw)


@pytest.mark.parametrize("inst_name", names(BRUTE_FORCE) + names(SMALL))
def test_plan_is_feasible_and_rescored(case, inst_name):
    inst = instance(inst_name)
    res = _solve(inst, case)
    verdict = is_feasible(res.plan, inst)
    assert verdict.ok, verdict.reason
    s = score(res.plan, inst)
    assert res.objective == pytest.approx(objective_of(s, res.objective_kind))
    m = case[1].get("max_collects_per_target", 1)
    assert res.plan.max_collects_per_target == m
    assert res.status is not SolutionStatus.NONE
    assert res.runtime >= 0
    assert res.plan.instance_fingerprint == inst.fingerprint


@pytest.mark.parametrize("inst_name", names(BRUTE_FORCE))
def test_optimal_claims_and_bounds(case, inst_name):
    inst = instance(inst_name)
    m = case[1].get("max_collects_per_target", 1)
    if m > 1 and inst.num_collects > BACKUP_BRUTE_FORCE_MAX:
        pytest.skip(f"brute force with backups on {inst.num_collects} "
                    f"collects takes 20 s to minutes (> "
                    f"{BACKUP_BRUTE_FORCE_MAX})")
    res = _solve(inst, case)
    best = brute_force_optimum(inst, res.objective_kind, m)
    assert res.objective <= best + 1e-9
    if res.status is SolutionStatus.OPTIMAL:
        assert res.objective == pytest.approx(best, abs=1e-6)
    if res.bound is not None:
        assert res.bound >= best - 1e-6


def test_same_seed_same_plan(case):
    inst = instance("random60")
    a, b = _solve(inst, case), _solve(inst, case)
    assert np.array_equal(a.plan.collects, b.plan.collects)


#: the solvers whose plan starts from a warm start, and that start
_WARM = {
    # the milp's start: greedy (both rules) and the repaired chain at the
    # least (the paper's graph and the polish only raise it)
    "milp": lambda inst, kind: heuristic_plan(inst, kind, polish_time=0.0,
                                              paper_graph=False),
    # cpsat's hint: the same warm start, with a shorter polish
    "cpsat": lambda inst, kind: heuristic_plan(inst, kind, polish_time=0.0,
                                               paper_graph=False),
    # graph's default warm start holds the probability greedy plan
    "graph": lambda inst, kind: greedy_plan(inst, "probability"),
    "greedy": lambda inst, kind: greedy_plan(inst),
}


def _value(inst, plan: Plan, kind: str) -> float:
    return objective_of(score(plan, inst), kind)


@pytest.mark.parametrize("inst_name", params(FLOOR))
def test_plan_is_at_least_its_warm_start(default_case, inst_name):
    """milp-cvxpy returned 0 collects (objective 0, "feasible") where its
    warm start held hundreds; no plan may be worse than its start."""
    name, opts = default_case
    warm = _WARM.get(name.split("-")[0])
    if warm is None:
        pytest.skip(f"{name} plans without a warm start")
    inst = instance(inst_name)
    res = solve(inst, solver=name, time_limit=1.0, threads=1, seed=0, **opts)
    floor = _value(inst, warm(inst, res.objective_kind), res.objective_kind)
    assert res.objective >= floor - 1e-9
    assert len(res.plan) > 0


@pytest.mark.parametrize("inst_name", params(FLOOR))
def test_plan_cut_by_its_limit_is_at_least_greedy(default_case, inst_name):
    """mcts returned one collect for a whole day when its limit cut it;
    a cut run of any solver holds at least the greedy plan."""
    name, opts = default_case
    inst = instance(inst_name)
    res = solve(inst, solver=name, time_limit=0.01, threads=1, seed=0,
                **opts)
    rule = "earliest" if name == "greedy" else "probability"
    floor = _value(inst, greedy_plan(inst, rule), res.objective_kind)
    if res.termination is not Termination.TIME_LIMIT:
        pytest.skip(f"{name} finished within 0.01 s")
    assert res.objective >= floor - 1e-9


def test_solver_returns_near_its_time_limit(default_case):
    """With --time-limit 1 graph returned after 98 s; a loose bound (the
    machine is shared) on a dense day: a 2 s limit, back within 12 s."""
    import time

    name, opts = default_case
    inst = instance("dense60")
    solve(instance("chain5"), solver=name, time_limit=10.0, threads=1,
          **opts)  # imports and compiled code loaded before the clock
    t0 = time.perf_counter()
    solve(inst, solver=name, time_limit=2.0, threads=1, seed=0, **opts)
    assert time.perf_counter() - t0 < 2.0 + 10.0


def test_robust_solver_returns_near_its_time_limit(robust_case):
    """The robust objectives ran 2.4-10 s past 2-10 s limits (the capture
    model's build, backup insertion, greedy's scenario rule); the same
    loose bound as above."""
    import time

    name, opts = robust_case
    inst = instance("dense60")
    solve(instance("chain5"), solver=name, time_limit=10.0, threads=1,
          **opts)  # imports and compiled code loaded before the clock
    t0 = time.perf_counter()
    res = solve(inst, solver=name, time_limit=2.0, threads=1, seed=0,
                **opts)
    assert time.perf_counter() - t0 < 2.0 + 10.0
    assert is_feasible(res.plan, inst).ok


# -- fleets ----------------------------------------------------------------------
_FLEET_BEST: dict[tuple[str, str, int], float] = {}


def _satellite_sequences(inst, s: int, m: int) -> list[tuple[int, ...]]:
    """Every sequence of satellite ``s``'s collects that its own slew model
    allows (the physical rule pair by pair, not the stored structure), at
    most ``m`` collects per target and one per window."""
    c = inst.collects
    lo, hi = (int(x) for x in inst.satellite_collect_ptr[s:s + 2])
    idx = np.arange(lo, hi)
    aa, bb = np.meshgrid(idx, idx, indexing="ij")
    ok = physical_may_follow(inst.satellites.slew(s), c.end[aa],
                             c.los_end[aa], c.start[bb], c.los_start[bb])
    out: list[tuple[int, ...]] = []

    def dfs(seq, count, windows):
        out.append(tuple(seq))
        for j, b in enumerate(idx):
            if seq and not ok[seq[-1] - lo, j]:
                continue
            t, w = int(c.target[b]), int(c.window[b])
            if count.get(t, 0) < m and w not in windows:
                dfs([*seq, int(b)], {**count, t: count.get(t, 0) + 1},
                    windows | {w})

    dfs([], {}, frozenset())
    return out


def fleet_brute_force(inst, kind: str, m: int = 1) -> float:
    """Best objective over every pair of per-satellite sequences (two
    satellites) with at most ``m`` collects per target across the fleet,
    scored as a plan of two named sequences. Sequences of one satellite
    with the same target counts and scenario captures score alike, so one
    of each such class is combined."""
    key = (inst.fingerprint, kind, m)
    if key in _FLEET_BEST:
        return _FLEET_BEST[key]
    assert inst.num_satellites == 2
    c, feas = inst.collects, inst.feasible
    classes = []
    for s in range(2):
        seen: dict[bytes, tuple[int, ...]] = {}
        for seq in _satellite_sequences(inst, s, m):
            count = np.bincount(c.target[list(seq)],
                                minlength=inst.num_targets)
            cap = np.zeros((inst.num_targets, inst.num_scenarios), bool)
            for b in seq:
                cap[c.target[b]] |= feas[b]
            seen.setdefault(count.tobytes() + cap.tobytes(), seq)
        classes.append([(np.frombuffer(k[:8 * inst.num_targets],
                                       dtype=np.int64), v)
                        for k, v in seen.items()])
    best = 0.0
    names = inst.satellites.name
    for n0, a in classes[0]:
        for n1, b in classes[1]:
            if (n0 + n1 > m).any():
                continue
            plan = Plan.from_sequences({names[0]: a, names[1]: b},
                                       max_collects_per_target=m)
            best = max(best, objective_of(score(plan, inst), kind))
    _FLEET_BEST[key] = best
    return best


@pytest.mark.parametrize("inst_name", [*names(FLEET), "fleet2_random8"])
def test_fleet_plan_is_one_sequence_per_satellite(case, inst_name):
    """Every solver plans a fleet: one sequence per satellite, each of its
    own collects and flyable by its own agility, rescored exactly."""
    inst = instance(inst_name)
    res = _solve(inst, case)
    assert is_feasible(res.plan, inst).ok
    seqs = res.plan.sequences()
    assert tuple(seqs) == inst.satellites.name
    c = inst.collects
    for s, seq in enumerate(seqs.values()):
        assert (inst.collect_satellite[seq] == s).all()
        slew = inst.satellites.slew(s)
        for i, j in zip(seq[:-1], seq[1:], strict=True):
            assert physical_may_follow(slew, c.end[i], c.los_end[i],
                                       c.start[j], c.los_start[j])
    s = score(res.plan, inst)
    assert res.objective == pytest.approx(objective_of(s, res.objective_kind))


@pytest.mark.parametrize("inst_name", names(FLEET))
def test_fleet_optimal_claims_and_bounds(case, inst_name):
    inst = instance(inst_name)
    m = case[1].get("max_collects_per_target", 1)
    res = _solve(inst, case)
    best = fleet_brute_force(inst, res.objective_kind, m)
    assert res.objective <= best + 1e-9
    if res.status is SolutionStatus.OPTIMAL:
        assert res.objective == pytest.approx(best, abs=1e-6)
    if res.bound is not None:
        assert res.bound >= best - 1e-6


def test_fleet_brute_force_sees_both_satellites():
    """The oracle is not one satellite's: its expected-reward optimum is
    at least either satellite's alone and beats it on the tiny fleet, and
    a backup (on the other satellite or pass) raises the CVaR optimum."""
    fleet_gain, backup_gain = [], []
    for name in names(FLEET):
        inst = instance(name)
        both = fleet_brute_force(inst, "expected")
        alone = max(objective_of(score(Plan(list(seq)), inst), "expected")
                    for s in range(2)
                    for seq in _satellite_sequences(inst, s, 1))
        assert both >= alone - 1e-9
        fleet_gain.append(both - alone)
        backup_gain.append(fleet_brute_force(inst, "cvar", 2)
                           - fleet_brute_force(inst, "cvar", 1))
    assert max(fleet_gain) > 1e-9
    assert max(backup_gain) > 1e-9
