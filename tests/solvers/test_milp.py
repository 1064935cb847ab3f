"""The MILP planners: exact on tiny instances, consistent across models.

Brute force enumerates every feasible plan (chains in time order, one
collect per target) of instances with a few dozen collects; both
formulations, all three front ends and every objective must reach its
optimum, and every plan must pass the shared scorer.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tasking_opt.engine.synthetic import chain_instance, random_instance
from tasking_opt.evaluate import is_feasible, score
from tasking_opt.exceptions import SolverError
from tasking_opt.plan import Plan
from tasking_opt.solvers import solve
from tasking_opt.solvers.base import SolutionStatus, Termination
from tasking_opt.solvers.heuristics.greedy import greedy_plan
from tasking_opt.solvers.milp.formulations.build import build
from tasking_opt.solvers.milp.formulations.conflicts import conflict_pairs
from tasking_opt.solvers.milp.methods.decompose import collect_weight
from tasking_opt.solvers.paths.lagrangian import lagrangian_bound
from tasking_opt.solvers.paths.values import PathValues

from ..helpers import TINY, tiny_instance


def brute_force(inst, weight) -> float:
    """Best total weight over all feasible plans, by depth-first search."""
    n = inst.num_collects
    tgt = inst.collects.target
    order = np.argsort(inst.collects.start, kind="stable")
    succ = {
        a: [b for b in order if inst.may_follow(a, b)] for a in range(n)
    }
    best = 0.0

    def dfs(a: int, used: frozenset, val: float) -> None:
        nonlocal best
        best = max(best, val)
        for b in succ[a]:
            if tgt[b] not in used:
                dfs(b, used | {tgt[b]}, val + weight[b])

    for a in range(n):
        dfs(a, frozenset({tgt[a]}), weight[a])
    return best


@pytest.fixture(scope="module", params=sorted(TINY))
def tiny(request):
    inst = TINY[request.param]()
    opt = {
        kind: brute_force(inst, collect_weight(inst, kind))
        for kind in ("nominal", "expected")
    }
    return inst, opt


@pytest.mark.parametrize("formulation", ["strong", "pairwise", "clique", "flow"])
@pytest.mark.parametrize("objective", ["nominal", "expected", "scenario"])
def test_matches_brute_force(tiny, formulation, objective):
    inst, opt = tiny
    res = solve(inst, solver="milp", formulation=formulation,
                objective=objective, threads=1, gap=0.0)
    want = opt["nominal" if objective == "nominal" else "expected"]
    assert res.termination == Termination.OPTIMAL
    assert res.status == SolutionStatus.OPTIMAL
    assert res.objective == pytest.approx(want, abs=1e-6)
    assert res.bound == pytest.approx(want, abs=1e-5)
    assert is_feasible(res.plan, inst)


@pytest.mark.parametrize("frontend", ["pyomo", "cvxpy"])
@pytest.mark.parametrize("formulation", ["strong", "pairwise", "clique", "flow"])
def test_front_ends_agree(frontend, formulation):
    inst = tiny_instance(8, 0)
    ref = solve(inst, solver="milp", formulation="strong",
                objective="expected", threads=1, gap=0.0)
    res = solve(inst, solver="milp", formulation=formulation,
                objective="expected", frontend=frontend, threads=1, gap=0.0)
    assert res.objective == pytest.approx(ref.objective, abs=1e-6)
    assert is_feasible(res.plan, inst)


def test_milp_cvxpy_registered_name():
    inst = tiny_instance(5, 1)
    a = solve(inst, solver="milp-cvxpy", objective="nominal", threads=1)
    b = solve(inst, solver="milp", objective="nominal", threads=1)
    assert a.details["frontend"] == "cvxpy"
    assert a.objective == pytest.approx(b.objective)


def test_scenario_objective_equals_expected_on_medium_instance():
    inst, _ = random_instance(40, horizon=3 * 3600.0, seed=3)
    e = solve(inst, solver="milp", objective="expected", threads=1, gap=0.0)
    s = solve(inst, solver="milp", objective="scenario", threads=1, gap=0.0)
    assert s.objective == pytest.approx(e.objective, abs=1e-6)
    assert s.objective == pytest.approx(s.score.planning_mean)


def test_conflict_pairs_match_pairwise_check():
    inst = tiny_instance(8, 1)
    n = inst.num_collects
    got = {tuple(sorted(map(int, p))) for p in conflict_pairs(inst)}
    a, b = np.triu_indices(n, 1)
    bad = ~inst.may_follow(a, b) & ~inst.may_follow(b, a)
    bad &= inst.collects.target[a] != inst.collects.target[b]
    want = set(zip(a[bad].tolist(), b[bad].tolist(), strict=True))
    assert got == want


@pytest.mark.parametrize("formulation", ["strong", "pairwise", "clique", "flow"])
def test_warm_start_vector_satisfies_model(formulation):
    inst, _ = random_instance(60, horizon=4 * 3600.0, seed=2)
    b = build(inst, formulation, "scenario")
    v = b.warm_start(greedy_plan(inst))
    assert v is not None
    r = b.model.matrix() @ v
    assert (r >= b.model.row_lower - 1e-9).all()
    assert (r <= b.model.row_upper + 1e-9).all()
    assert set(np.unique(v[: b.ls.size])) <= {0.0, 1.0}


def test_initial_plan_is_a_floor():
    inst, _ = random_instance(60, horizon=4 * 3600.0, seed=2)
    init = greedy_plan(inst)
    res = solve(inst, solver="milp", objective="nominal",
                initial_plan=init, threads=1)
    assert res.objective >= score(init, inst).nominal - 1e-9


def test_time_limit_returns_plan_and_bound():
    inst, _ = random_instance(300, horizon=6 * 3600.0, seed=0)
    res = solve(inst, solver="milp", formulation="pairwise",
                objective="expected", time_limit=1.0, threads=1)
    assert res.status in (SolutionStatus.FEASIBLE, SolutionStatus.OPTIMAL)
    assert is_feasible(res.plan, inst)
    assert res.bound is not None
    assert res.bound >= res.objective - 1e-6
    if res.status == SolutionStatus.FEASIBLE:
        assert res.termination == Termination.TIME_LIMIT
    assert res.solver_version.startswith("HiGHS")


@pytest.mark.parametrize(
    ("method", "bound"),
    [("rolling", "lagrangian"), ("lns", "lagrangian"), ("lns", "lp")],
)
def test_decomposition_feasible_with_valid_bound(method, bound):
    inst, _ = random_instance(50, horizon=4 * 3600.0, seed=4)
    exact = solve(inst, solver="milp", objective="expected", threads=1,
                  gap=0.0)
    res = solve(inst, solver="milp", objective="expected", method=method,
                block=1200.0, overlap=300.0, time_limit=8.0, threads=1,
                bound=bound)
    assert is_feasible(res.plan, inst)
    assert res.objective <= exact.objective + 1e-6
    assert res.bound >= exact.objective - 1e-6
    assert res.objective >= score(greedy_plan(inst), inst).expected - 1e-9
    if bound == "lagrangian":
        # the bound runs first and its best repaired path seeds the plan
        assert res.details["bound_source"] == "lagrangian"
        assert res.objective >= res.details["lagrangian_plan"] - 1e-6


def test_decomposition_starts_from_the_repaired_path(monkeypatch):
    from tasking_opt.solvers import make_params
    from tasking_opt.solvers.base import Timer
    from tasking_opt.solvers.milp.methods import decompose

    # no warm start: the rolling horizon is handed the Lagrangian's best
    # repaired path as its start (here it returns it unchanged)
    seen = []

    def spy(day, init, *args):
        seen.append(float(day.w[init].sum()))
        return init

    monkeypatch.setattr(decompose, "rolling_horizon", spy)
    inst, _ = random_instance(120, horizon=4 * 3600.0, seed=6)
    params = make_params("milp", threads=1, time_limit=2.0)
    dec = decompose.solve_decomposed(inst, params, "rolling", None,
                                     Timer(2.0))
    assert seen == [pytest.approx(dec.details["lagrangian_plan"])]
    value = score(dec.plan, inst).expected
    assert is_feasible(dec.plan, inst)
    assert dec.details["lagrangian_plan"] > 0
    assert value >= dec.details["lagrangian_plan"] - 1e-6
    assert dec.bound >= value - 1e-6


def test_lns_from_a_warm_start_skips_the_rolling_horizon(monkeypatch):
    from tasking_opt.solvers import make_params
    from tasking_opt.solvers.base import Timer
    from tasking_opt.solvers.milp.methods import decompose

    calls = []
    real = decompose.rolling_horizon

    def spy(*args):
        calls.append(1)
        return real(*args)

    monkeypatch.setattr(decompose, "rolling_horizon", spy)
    inst, _ = random_instance(120, horizon=4 * 3600.0, seed=6)
    params = make_params("milp", threads=1, time_limit=3.0)
    start = greedy_plan(inst)
    dec = decompose.solve_decomposed(inst, params, "lns", start, Timer(3.0))
    assert calls == []
    assert is_feasible(dec.plan, inst)
    assert (score(dec.plan, inst).expected
            >= score(start, inst).expected - 1e-9)
    decompose.solve_decomposed(inst, params, "lns", None, Timer(3.0))
    assert calls == [1]


def test_longest_path_and_lagrangian_bound():
    inst = tiny_instance(6, 2)
    w = collect_weight(inst, "nominal")
    value, path = PathValues(inst).best_path(w)
    assert value == pytest.approx(w[path].sum())
    if path.size > 1:
        assert inst.may_follow(path[:-1], path[1:]).all()
    opt = brute_force(inst, w)
    lag = lagrangian_bound(inst, w, iterations=30)
    assert lag.bound >= opt - 1e-6
    assert is_feasible(Plan(lag.plan), inst)


def test_export_writes_readable_lp(tmp_path):
    import highspy

    inst = tiny_instance(5, 1)
    out = tmp_path / "m.lp"
    res = solve(inst, solver="milp", export=str(out), threads=1)
    text = out.read_text()
    assert text.lower().startswith(("\\", "max", "obj"))
    assert "bin" in text.lower()
    assert "x_0" in text and "one_per_target_0" in text
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.readModel(str(out))
    h.run()
    assert h.getInfo().objective_function_value == pytest.approx(
        res.objective, abs=1e-6
    )
    assert res.details["export"] == str(out)


def test_export_mps(tmp_path):
    out = tmp_path / "m.mps"
    solve(chain_instance(3), solver="milp", export=str(out))
    assert "ROWS" in out.read_text()


@pytest.mark.parametrize(
    ("kw", "msg"),
    [
        ({"formulation": "cliques"}, "formulation"),
        ({"presolve": "maybe"}, "presolve"),
        ({"objective": "profit"}, "objective"),
        ({"frontend": "gurobi"}, "frontend"),
        ({"method": "magic"}, "method"),
        ({"time_limit": -1}, "time limit"),
        ({"block": 0}, "block"),
        ({"export": "model.txt"}, ".lp or .mps"),
        ({"method": "lns", "frontend": "pyomo"}, "needs frontend"),
        ({"formulaton": "strong"}, "unknown option"),
    ],
)
def test_bad_options(kw, msg):
    with pytest.raises(SolverError, match=msg):
        solve(chain_instance(3), solver="milp", **kw)


def test_empty_bound_is_finite_for_no_collects():
    res = solve(chain_instance(1), solver="milp", objective="nominal")
    assert res.objective == 1.0
    assert math.isfinite(res.bound)


@pytest.mark.parametrize(
    "name", ["milp-pairwise", "milp-strong", "milp-strong-scenario",
             "milp-flow",
             "milp-lns"],
)
def test_solver_settings_files_load_and_solve(name):
    from pathlib import Path

    from tasking_opt.cli.solve import load_config

    root = Path(__file__).resolve().parents[2]
    cfg = load_config(root / "models" / "solvers" / f"{name}.toml")
    assert cfg["solver"] == "milp"
    kw = dict(cfg["options"])
    kw["time_limit"] = 5.0
    if kw.get("method") == "lns":
        kw["block"] = 20.0
    res = solve(chain_instance(4), solver="milp", threads=1, **kw)
    assert res.objective == pytest.approx(4.0)


@pytest.mark.slow
def test_day_of_1200_targets_proven_optimal_by_pairwise():
    inst, _ = random_instance(1200, horizon=86400.0, seed=0)
    res = solve(inst, solver="milp", formulation="pairwise",
                objective="expected", threads=1, time_limit=300.0)
    assert res.termination == Termination.OPTIMAL
    assert res.objective == pytest.approx(1180.6, abs=1e-6)


@pytest.mark.parametrize(("seed", "rate"), [(0, 1.0), (1, 1.0), (2, 0.1),
                                           (3, 0.05)])
def test_clique_rows_are_cliques_covering_every_conflict(seed, rate):
    # slow slews (0.05-0.1 deg/s) give non-monotone runs: pair rows remain
    inst, _ = random_instance(30, horizon=2 * 3600.0, seed=seed,
                              slew_rate=rate)
    b = build(inst, "clique", "expected")
    rows = next(r for r in b.model.rows if r.name == "clique")
    A = b.model.matrix()[rows.offset: rows.offset + rows.size]
    n = inst.num_collects
    a, c = np.triu_indices(n, 1)
    conflict = ~inst.may_follow(a, c) & ~inst.may_follow(c, a)
    same = inst.collects.target[a] == inst.collects.target[c]
    covered = np.zeros((n, n), dtype=bool)
    for r in range(A.shape[0]):
        cols = A.indices[A.indptr[r]: A.indptr[r + 1]]
        i, j = np.meshgrid(cols, cols, indexing="ij")
        off = i != j
        # a clique: every two of its collects conflict or share a target
        assert (~inst.may_follow(i[off], j[off])
                & ~inst.may_follow(j[off], i[off])
                | (inst.collects.target[i[off]]
                   == inst.collects.target[j[off]])).all()
        covered[i[off], j[off]] = True
    assert covered[a[conflict & ~same], c[conflict & ~same]].all()


def test_clique_lp_is_between_optimum_and_pairwise():
    from tasking_opt.solvers.milp.backends.highs import solve_highs

    inst, _ = random_instance(200, horizon=6 * 3600.0, seed=4)
    # the flow LP by IPM: HiGHS 1.16.1's dual simplex takes 104 s on it
    # (IPM 3.3 s), the other two 1 s together
    lp = {f: solve_highs(build(inst, f, "expected").model, relax=True,
                         threads=1,
                         lp_solver="ipm" if f == "flow" else None).objective
          for f in ("pairwise", "clique", "flow")}
    opt = solve(inst, solver="milp", formulation="clique", gap=0.0,
                threads=1, time_limit=60).objective
    assert lp["pairwise"] >= lp["clique"] - 1e-6 >= opt - 1e-5
    assert lp["flow"] >= opt - 1e-5
    # and strictly tighter than the pair rows on this day
    assert lp["clique"] < lp["pairwise"] - 1e-3


@pytest.mark.parametrize("presolve", ["on", "off"])
def test_presolve_setting_does_not_change_the_optimum(presolve):
    inst = tiny_instance(8, 0)
    ref = solve(inst, solver="milp", method="direct", gap=0.0, threads=1)
    res = solve(inst, solver="milp", method="direct", presolve=presolve,
                gap=0.0, threads=1)
    assert res.status is SolutionStatus.OPTIMAL
    assert res.objective == pytest.approx(ref.objective, abs=1e-9)


def test_auto_solves_small_days_as_one_clique_milp():
    inst = tiny_instance(6, 2)
    res = solve(inst, solver="milp", threads=1)
    assert res.details["method"] == "direct"
    assert res.details["formulation"] == "clique"
    assert res.status is SolutionStatus.OPTIMAL


def test_rolling_out_of_budget_finishes_with_the_warm_start():
    from tasking_opt.solvers import make_params
    from tasking_opt.solvers.base import SolveParams, Timer
    from tasking_opt.solvers.milp.methods.decompose import (
        _Day,
        rolling_horizon,
    )

    inst, _ = random_instance(200, horizon=6 * 3600.0, seed=5)
    init = greedy_plan(inst).collects
    params = make_params("milp", threads=1)
    assert isinstance(params, SolveParams)
    day = _Day(inst, "expected", params)
    # a zero budget: no block is solved, the warm start is the plan
    plan = rolling_horizon(day, init, 1800.0, 300.0, Timer(60.0), 0.0)
    assert is_feasible(Plan(plan), inst)
    assert day.w[plan].sum() >= day.w[init].sum() - 1e-9
    # a small budget: some blocks solved, the rest from the warm start
    plan = rolling_horizon(day, init, 1800.0, 300.0, Timer(60.0), 0.3)
    assert is_feasible(Plan(plan), inst)


def test_clock_guard_interrupts_highs_and_keeps_its_start(monkeypatch):
    # HiGHS checks its own time limit between phases only; the guard's
    # callbacks stop it inside them. A deadline already past must stop the
    # solve at once, and the warm start must come back as the plan.
    from tasking_opt.solvers.milp.backends import highs as matrix

    inst, _ = random_instance(300, horizon=8 * 3600.0, seed=3)
    ref = solve(inst, solver="milp", method="direct", threads=1,
                gap=0.0, time_limit=60)
    assert ref.status is SolutionStatus.OPTIMAL
    guard = matrix._guard_clock
    monkeypatch.setattr(matrix, "_guard_clock",
                        lambda h, deadline: guard(h, 0.0))
    res = solve(inst, solver="milp", method="direct", threads=1,
                gap=0.0, time_limit=60)
    assert res.termination is Termination.TIME_LIMIT
    assert res.status is SolutionStatus.FEASIBLE
    assert is_feasible(res.plan, inst)
    assert res.objective <= ref.objective + 1e-9
    assert res.bound >= ref.objective - 1e-9


def test_no_time_for_the_root_means_kicks_not_highs(monkeypatch):
    # when the time left after the build cannot cover HiGHS's root, the
    # MILP is not run: the ejection search gets the time, the bound is the
    # Lagrangian one, and the plan is at least the warm start
    from tasking_opt.solvers.milp import solver as milp_solver

    inst, _ = random_instance(300, horizon=8 * 3600.0, seed=3)
    ref = solve(inst, solver="milp", method="direct", threads=1,
                gap=0.0, time_limit=60)
    assert ref.status is SolutionStatus.OPTIMAL
    assert "highs_skipped" not in ref.details
    warm = milp_solver.heuristic_plan(inst, "expected", kicks=0)
    monkeypatch.setattr(milp_solver, "ROOT_S_PER_NONZERO", 1e6)
    res = solve(inst, solver="milp", method="direct", threads=1,
                time_limit=3, initial_plan=warm)
    assert res.details["highs_skipped"] is True
    assert res.details["bound_source"] == "lagrangian"
    assert is_feasible(res.plan, inst)
    w = collect_weight(inst, "expected")
    assert res.objective >= w[warm.collects].sum() - 1e-9
    assert ref.objective - 1e-9 <= res.bound
    assert res.objective <= ref.objective + 1e-9


def test_direct_starts_from_the_lagrangian_plan_without_a_warm_start(
        monkeypatch):
    # no heuristic warm start: the subgradient's best filled path is the
    # start, so even where HiGHS is skipped the plan is not empty
    from tasking_opt.solvers.milp import solver as milp_solver

    inst, _ = random_instance(300, horizon=8 * 3600.0, seed=3)
    monkeypatch.setattr(milp_solver, "ROOT_S_PER_NONZERO", 1e6)
    res = solve(inst, solver="milp", method="direct", threads=1,
                time_limit=3, warm_start=False)
    assert res.details["highs_skipped"] is True
    assert is_feasible(res.plan, inst)
    assert res.objective > 0.5 * res.bound


@pytest.mark.parametrize("rows_per_column, expected", [(3, "on"), (60, "off")])
def test_auto_presolve_off_on_dense_models(rows_per_column, expected):
    # HiGHS's presolve ignored a 2.6-s limit for 30 s on a dense engine
    # block (204 nonzeros per column): auto turns it off above 50
    from tasking_opt.solvers.milp.backends.highs import solve_highs
    from tasking_opt.solvers.milp.formulations.model import LinearModel

    n = 40
    m = LinearModel()
    m.add_columns("x", n, integer=True)
    rng = np.random.default_rng(0)
    rows = rows_per_column * n // 4  # rows of 4 columns each
    cols = np.concatenate([rng.choice(n, 4, replace=False)
                           for _ in range(rows)])
    m.add_rows("pack", rows, np.repeat(np.arange(rows), 4), cols, 1.0,
               -np.inf, 1.0)
    m.cost = rng.uniform(0.5, 1.0, n)
    out = solve_highs(m, time_limit=30, threads=1)
    assert out.details["presolve"] == expected
    # its sub-MIP presolves without watching the clock either
    assert out.details["root_reduced_cost_heuristic"] == expected
    assert out.status is SolutionStatus.OPTIMAL
    x = out.values > 0.5
    assert (m.matrix() @ x <= 1).all()


def test_direct_proves_a_warm_start_that_meets_the_lagrangian_bound():
    # every collect may follow every earlier one: the trivial bound (each
    # target at its best collect) is attained by greedy, and the dual
    # proves it before any MILP is built
    inst = chain_instance(12)
    res = solve(inst, solver="milp", method="direct", threads=1)
    assert res.status is SolutionStatus.OPTIMAL
    assert res.details["bound_source"] == "lagrangian"
    assert "rows" not in res.details
    assert res.objective == pytest.approx(res.bound)


@pytest.mark.parametrize("objective", ["nominal", "expected", "scenario"])
def test_direct_lagrangian_bound_is_valid(tiny, objective):
    inst, opt = tiny
    res = solve(inst, solver="milp", method="direct", objective=objective,
                threads=1)
    kind = "nominal" if objective == "nominal" else "expected"
    assert res.details["lagrangian_bound"] >= opt[kind] - 1e-6
    assert res.bound >= opt[kind] - 1e-6
    assert res.objective == pytest.approx(opt[kind], abs=1e-6)


def test_time_limited_direct_bound_is_the_smaller_valid_one():
    # 150 targets in 4 h: proven in ~3 s without a limit, not in 2 s
    inst, _ = random_instance(150, horizon=4 * 3600.0, seed=0)
    exact = solve(inst, solver="milp", objective="expected", threads=1)
    res = solve(inst, solver="milp", method="direct", objective="expected",
                time_limit=2.0, threads=1)
    assert exact.termination == Termination.OPTIMAL
    assert res.bound >= exact.objective - 1e-6
    if "lagrangian_bound" in res.details:
        assert res.bound <= res.details["lagrangian_bound"] + 1e-6


def test_target_lns_regions_stay_local_on_multi_pass_targets(monkeypatch):
    from tasking_opt.solvers import make_params
    from tasking_opt.solvers.base import Timer
    from tasking_opt.solvers.milp.methods.decompose import (
        _Day,
        target_lns_pass,
    )

    # a day where targets have their best collects on several passes:
    # each neighbourhood is the planned collect's region plus the region
    # of ONE window of best collects, never a span over several passes
    inst, _ = random_instance(150, horizon=86400.0, seed=3)
    params = make_params("milp", threads=1)
    day = _Day(inst, "expected", params)
    seen = []
    real = day.solve_sub

    def spy(idx, warm, time_limit, want_duals=False):
        seen.append(idx.copy())
        return real(idx, warm, time_limit)

    monkeypatch.setattr(day, "solve_sub", spy)
    plan = greedy_plan(inst).collects
    region = 300
    new, _ = target_lns_pass(day, plan, Timer(60.0), 60.0, region, 2.0)
    assert is_feasible(Plan(new), inst)
    assert day.w[new].sum() >= day.w[plan].sum() - 1e-9
    assert seen
    span = float(inst.collects.start.max() - inst.collects.start.min())
    r = 0.5 * region * span / inst.num_collects
    longest = float((inst.windows.end - inst.windows.start).max())
    for idx in seen:
        s = np.sort(inst.collects.start[idx])
        cut = int(np.argmax(np.diff(s))) + 1 if s.size > 1 else s.size
        for part in (s[:cut], s[cut:]):
            if part.size:
                assert part[-1] - part[0] <= 4 * r + longest + 1e-6


def _optimum_without_one(inst):
    """The exact plan, and that plan with one target left out whose slot
    stays free (so putting it back is always feasible)."""
    res = solve(inst, solver="milp", time_limit=60, threads=1)
    assert res.termination == Termination.OPTIMAL
    plan = np.asarray(res.plan.collects, dtype=np.int64)
    w = collect_weight(inst, "expected")
    drop = int(np.argmax(w[plan]))
    return res, plan, np.delete(plan, drop), int(inst.collects.target[
        plan[drop]])


def test_target_lns_puts_a_left_out_target_back():
    from tasking_opt.solvers import make_params
    from tasking_opt.solvers.base import Timer
    from tasking_opt.solvers.milp.methods.decompose import (
        _Day,
        target_lns_pass,
    )

    inst, _ = random_instance(60, horizon=3 * 3600.0, seed=5)
    res, _, plan, t = _optimum_without_one(inst)
    day = _Day(inst, "expected", make_params("milp", threads=1))
    assert t not in inst.collects.target[plan]
    new, moved = target_lns_pass(day, plan, Timer(60.0), 60.0, 150, 2.0)
    assert is_feasible(Plan(new), inst)
    assert moved >= 1 and t in inst.collects.target[new]
    assert day.w[new].sum() == pytest.approx(res.objective, abs=1e-6)
    # focus elsewhere: the left-out target stays out
    focus = np.ones(inst.num_targets, dtype=bool)
    focus[t] = False
    kept, _ = target_lns_pass(day, plan, Timer(60.0), 60.0, 150, 2.0,
                              focus=focus)
    assert t not in inst.collects.target[kept]


def test_target_lns_blocked_move_frees_the_neighbours_other_passes(
        monkeypatch):
    from tasking_opt.solvers import make_params
    from tasking_opt.solvers.base import Timer
    from tasking_opt.solvers.milp.methods import decompose
    from tasking_opt.solvers.milp.methods.decompose import (
        _Day,
        target_lns_pass,
    )

    # a crowded day: left-out targets whose slot is taken; a failed
    # neighbourhood is retried with regions around the other windows of
    # the targets planned next to it
    inst, _ = random_instance(150, horizon=6 * 3600.0, seed=2)
    day = _Day(inst, "expected", make_params("milp", threads=1))
    plan = greedy_plan(inst).collects
    calls = []
    real = decompose._move_into

    def spy(day_, plan_, regs, gap, time_limit):
        calls.append(len(decompose._merged(regs, gap)))
        return real(day_, plan_, regs, gap, time_limit)

    monkeypatch.setattr(decompose, "_move_into", spy)
    new, _ = target_lns_pass(day, plan, Timer(60.0), 60.0, 150, 1.0)
    assert is_feasible(Plan(new), inst)
    assert day.w[new].sum() >= day.w[plan].sum() - 1e-9
    assert max(calls) > 2  # some retry spanned more than two regions
    calls.clear()
    target_lns_pass(day, plan, Timer(60.0), 60.0, 150, 1.0, chain=False)
    assert max(calls) <= 2


def test_target_lns_stops_at_a_known_bound():
    from tasking_opt.solvers import make_params
    from tasking_opt.solvers.base import Timer
    from tasking_opt.solvers.milp.methods.decompose import _Day, target_lns

    inst, _ = random_instance(60, horizon=3 * 3600.0, seed=5)
    res, _, plan, _ = _optimum_without_one(inst)
    day = _Day(inst, "expected", make_params("milp", threads=1))
    solved = []
    real = day.solve_sub
    day.solve_sub = lambda *a, **k: solved.append(1) or real(*a, **k)
    new, _ = target_lns(day, plan, Timer(60.0), 60.0, sizes=(150, 300),
                        sub_time=2.0, stop_at=res.objective)
    assert day.w[new].sum() == pytest.approx(res.objective, abs=1e-6)
    assert len(solved) == 1  # the first move met the bound: no more


@pytest.mark.parametrize("gate", [0.0, 0.5])
def test_direct_runs_the_ng_relaxation_only_where_it_binds(monkeypatch,
                                                           gate):
    # a busy day whose no-return bound is below the trivial one: with the
    # gate at 0 the ng steps run before the MILP, the MILP still proves
    # the same optimum; with the gate above the day's gaps they do not run
    import tasking_opt.solvers.milp.solver as milp_solver

    inst = random_instance(60, horizon=6 * 3600.0, seed=7)[0]
    monkeypatch.setattr(milp_solver, "NG_DIRECT_GAP", 0.5)
    ref = solve(inst, solver="milp", method="direct", threads=1, gap=0.0,
                components=False, warm_start=False)
    assert ref.details["ng_iterations"] == 0
    assert ref.status is SolutionStatus.OPTIMAL
    monkeypatch.setattr(milp_solver, "NG_DIRECT_GAP", gate)
    res = solve(inst, solver="milp", method="direct", threads=1, gap=0.0,
                components=False, warm_start=False, time_limit=30)
    assert (res.details["ng_iterations"] > 0) == (gate == 0.0)
    assert res.status is SolutionStatus.OPTIMAL
    assert res.objective == pytest.approx(ref.objective, abs=1e-6)


def _window_spy(inst):
    """A ``_Day`` whose subproblems are recorded as (collects, limit)."""
    from tasking_opt.solvers import make_params
    from tasking_opt.solvers.milp.methods.decompose import _Day

    day = _Day(inst, "expected", make_params("milp", threads=1))
    seen = []
    real = day.solve_sub

    def spy(idx, warm, time_limit, want_duals=False):
        seen.append((idx.size, time_limit))
        return real(idx, warm, time_limit)

    day.solve_sub = spy
    return day, seen


def _build_spy(monkeypatch):
    """Record each LNS model built as (formulation, collects); the ng
    stage of lagrangian-fixing gets a tenth of the time left, so the
    windows get the rest."""
    from tasking_opt.solvers.milp.methods import decompose, fixing

    seen = []
    real = decompose.build

    def spy(inst, formulation, kind, idx=None):
        seen.append((formulation, 0 if idx is None else idx.size))
        return real(inst, formulation, kind, idx)

    monkeypatch.setattr(decompose, "build", spy)
    monkeypatch.setattr(fixing, "NG_SHARE", 0.1)
    return seen


def test_lns_windows_hold_at_most_their_collects_and_time():
    from tasking_opt.solvers.base import Timer
    from tasking_opt.solvers.milp.methods.decompose import LNS_GROWTH, lns

    inst, _ = random_instance(200, horizon=6 * 3600.0, seed=2)
    day, seen = _window_spy(inst)
    plan = greedy_plan(inst).collects
    new, _ = lns(day, plan, 5700.0, Timer(60.0), 20.0, 0,
                 collects=150, sub_time=0.5)
    assert is_feasible(Plan(new), inst)
    assert day.w[new].sum() >= day.w[plan].sum() - 1e-9
    # one sweep alone needs a window per ~150 collects
    assert len(seen) >= inst.num_collects // 150
    first = seen[: inst.num_collects // 150]
    assert max(k for k, _ in first) <= 150
    assert max(t for _, t in first) <= 0.5
    # later passes may grow the windows, never past LNS_GROWTH times
    assert max(k for k, _ in seen) <= 150 * LNS_GROWTH
    assert max(t for _, t in seen) <= 0.5 * LNS_GROWTH + 1e-9


def test_lns_grows_its_windows_at_a_local_optimum_then_stops():
    from tasking_opt.solvers.base import Timer
    from tasking_opt.solvers.milp.methods.decompose import LNS_GROWTH, lns

    inst, _ = random_instance(60, horizon=2 * 3600.0, seed=4)
    day, seen = _window_spy(inst)
    plan = greedy_plan(inst).collects
    timer = Timer(300.0)
    new, passes = lns(day, plan, 5700.0, timer, 300.0, 0, collects=20,
                      sub_time=0.5)
    assert is_feasible(Plan(new), inst)
    # 20 -> 40 -> 80 collects: one pass at each size after the first
    assert passes >= 4
    # it ended by itself, long before the deadline
    assert timer.elapsed < 150.0
    assert max(t for _, t in seen) == pytest.approx(0.5 * LNS_GROWTH)
    assert 20 < max(k for k, _ in seen) <= 20 * LNS_GROWTH


@pytest.mark.parametrize("method", ["lns", "lagrangian-fixing"])
def test_lns_options_reach_the_windows(monkeypatch, method):
    from tasking_opt.solvers.milp.methods import decompose

    seen = _build_spy(monkeypatch)
    inst, _ = random_instance(200, horizon=6 * 3600.0, seed=2)
    # a start and no bound stage: the time goes to the windows, even on
    # a loaded machine
    res = solve(inst, solver="milp", method=method, threads=1,
                time_limit=8.0, lns_formulation="flow", lns_collects=150,
                lns_time=0.5, fix_collects=50, fix_iterations=20,
                bound="none", initial_plan=greedy_plan(inst))
    assert is_feasible(res.plan, inst)
    assert seen and {f for f, _ in seen} == {"flow"}
    assert seen[0][1] <= 150
    assert max(k for _, k in seen) <= 150 * decompose.LNS_GROWTH


@pytest.mark.parametrize("opt, value", [
    ("lns_collects", 0), ("lns_time", -1.0), ("lns_formulation", "tree"),
])
def test_bad_lns_options_are_refused(opt, value):
    inst, _ = random_instance(20, horizon=3600.0, seed=0)
    with pytest.raises(SolverError, match=opt):
        solve(inst, solver="milp", **{opt: value})


@pytest.mark.parametrize("method, form, limit", [
    ("lns", "flow", 10.0), ("lagrangian-fixing", "clique", 2.0),
])
def test_lns_windows_default_by_method(monkeypatch, method, form, limit):
    from tasking_opt.solvers.milp.methods import decompose

    seen = _build_spy(monkeypatch)
    limits = []
    real_highs = decompose.solve_highs

    def spy_highs(model, **kw):
        limits.append(kw["time_limit"])
        return real_highs(model, **kw)

    monkeypatch.setattr(decompose, "solve_highs", spy_highs)
    inst, _ = random_instance(200, horizon=6 * 3600.0, seed=2)
    res = solve(inst, solver="milp", method=method, threads=1,
                time_limit=15.0, fix_collects=50, fix_iterations=20,
                bound="none", initial_plan=greedy_plan(inst))
    assert is_feasible(res.plan, inst)
    assert seen and {f for f, _ in seen} == {form}
    assert limits[0] == pytest.approx(limit)
    assert decompose.LNS_FLOW_SUB_S == 10.0 and decompose.LNS_SUB_S == 2.0
