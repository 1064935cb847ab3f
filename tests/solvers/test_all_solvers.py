"""One suite, every solver: feasibility, scoring, exactness, determinism.

Every registered solver (or those named with ``--solvers a,b``) runs on the
brute-force and small instances of the registry in tests/helpers.py. Its
plan must pass the shared scorer; a solver that claims optimality must match
brute-force enumeration; a bound must never be below the true optimum; and
the same seed must give the same plan.
"""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.evaluate import is_feasible, score
from tasking_opt.solvers import get_solver, solve, solver_names
from tasking_opt.solvers.base import SolutionStatus, objective_of

from ..helpers import BRUTE_FORCE, SMALL, instance, names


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
    return out


def pytest_generate_tests(metafunc):
    if "case" in metafunc.fixturenames:
        chosen = metafunc.config.getoption("--solvers")
        cases = _cases()
        if chosen:
            keep = set(chosen.split(","))
            cases = [c for c in cases if c[0] in keep]
        metafunc.parametrize(
            "case", cases,
            ids=[n + "".join(f"-{v}" for v in o.values()) for n, o in cases],
        )


_BEST: dict[tuple[str, str], float] = {}


def brute_force_optimum(inst, kind: str) -> float:
    """Best objective over every feasible plan (DFS over successors)."""
    key = (inst.fingerprint, kind)
    if key not in _BEST:
        _BEST[key] = _brute_force(inst, kind)
    return _BEST[key]


def _brute_force(inst, kind: str) -> float:
    c = inst.collects
    best = 0.0
    from tasking_opt.plan import Plan

    def value(plan):
        return objective_of(score(Plan(plan), inst), kind)

    def dfs(plan, cand, taken):
        nonlocal best
        best = max(best, value(plan)) if plan else best
        for b in cand:
            t = c.target[b]
            if t in taken:
                continue
            dfs([*plan, int(b)], inst.successors(int(b)), taken | {t})

    dfs([], np.arange(inst.num_collects), frozenset())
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
    assert res.status is not SolutionStatus.NONE
    assert res.runtime >= 0
    assert res.plan.instance_fingerprint == inst.fingerprint


@pytest.mark.parametrize("inst_name", names(BRUTE_FORCE))
def test_optimal_claims_and_bounds(case, inst_name):
    inst = instance(inst_name)
    res = _solve(inst, case)
    best = brute_force_optimum(inst, res.objective_kind)
    assert res.objective <= best + 1e-9
    if res.status is SolutionStatus.OPTIMAL:
        assert res.objective == pytest.approx(best, abs=1e-6)
    if res.bound is not None:
        assert res.bound >= best - 1e-6


def test_same_seed_same_plan(case):
    inst = instance("random60")
    a, b = _solve(inst, case), _solve(inst, case)
    assert np.array_equal(a.plan.collects, b.plan.collects)
