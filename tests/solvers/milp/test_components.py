"""The exact split of a day into conflict components (milp ``direct``)."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.evaluate import is_feasible
from tasking_opt.solvers import solve
from tasking_opt.solvers.base import SolutionStatus, Termination
from tasking_opt.solvers.base import collect_weights as collect_weight
from tasking_opt.solvers.heuristics.warm_start import heuristic_plan
from tasking_opt.solvers.milp.formulations.conflicts import conflict_pairs
from tasking_opt.solvers.milp.methods import direct
from tasking_opt.solvers.milp.methods.components import (
    target_components,
    unfit_targets,
)


@pytest.fixture(scope="module")
def split_day():
    # 300 targets over a day: 23 components, one left to a MILP (the
    # Lagrangian bound alone does not prove the warm start)
    return random_instance(300, horizon=86400.0, seed=0)[0]


def test_components_hold_every_conflict(split_day):
    inst = split_day
    n, label, pairs = target_components(inst)
    assert n > 1
    p = conflict_pairs(inst)
    t = inst.collects.target
    assert (label[t[p[:, 0]]] == label[t[p[:, 1]]]).all()
    assert int(pairs.sum()) == p.shape[0]
    # and the labels are not all alike: two targets that never conflict
    # with each other's component stay apart
    assert np.unique(label).shape[0] == n


def test_split_solve_equals_one_milp(split_day):
    inst = split_day
    one = solve(inst, solver="milp", method="direct", components=False,
                gap=0.0, threads=1)
    split = solve(inst, solver="milp", method="direct", gap=0.0, threads=1)
    assert one.status is SolutionStatus.OPTIMAL
    assert split.status is SolutionStatus.OPTIMAL
    assert split.termination is Termination.OPTIMAL
    assert split.objective == pytest.approx(one.objective, abs=1e-6)
    assert split.bound == pytest.approx(one.objective, abs=1e-6)
    assert is_feasible(split.plan, inst)
    d = split.details
    assert d["bound_source"] == "components"
    assert d["components"] > 1
    assert d["components_by_milp"] >= 1
    assert d["lone_targets"] + d["components_from_warm_start"] >= 1


@pytest.mark.parametrize("objective", ["nominal", "scenario"])
def test_split_solve_other_objectives(split_day, objective):
    inst = split_day
    one = solve(inst, solver="milp", method="direct", components=False,
                objective=objective, gap=0.0, threads=1)
    split = solve(inst, solver="milp", method="direct", objective=objective,
                  gap=0.0, threads=1)
    assert split.objective == pytest.approx(one.objective, abs=1e-6)
    assert is_feasible(split.plan, inst)


def test_no_time_for_any_component_means_kicks(monkeypatch, split_day):
    # every component too big for the time left: none is built, the warm
    # start is kept and the rest of the time goes to ejection kicks; the
    # plan never falls below the warm start and the bound stays valid
    inst = split_day
    exact = solve(inst, solver="milp", method="direct", gap=0.0, threads=1)
    warm = heuristic_plan(inst, "expected", kicks=0)
    w = collect_weight(inst, "expected")
    monkeypatch.setattr(direct, "ROOT_S_PER_NONZERO", 1e6)
    res = solve(inst, solver="milp", method="direct", threads=1,
                time_limit=3, initial_plan=warm)
    runs = res.details["component_runs"]
    assert runs and all(r["termination"] == "skipped" for r in runs)
    assert is_feasible(res.plan, inst)
    assert res.objective >= w[warm.collects].sum() - 1e-9
    assert exact.objective - 1e-9 <= res.bound
    assert res.objective <= exact.objective + 1e-9


@pytest.mark.parametrize("by", ["kicks", "target_moves"])
def test_kicks_that_meet_the_summed_bound_prove_the_plan(monkeypatch, by):
    # a day whose optimum is its trivial bound, every component too big
    # for the time left and a Lagrangian that proves nothing: the target
    # moves (or, without them, the kicks) bring the plan up to the sum of
    # the components' (trivial) bounds, which proves it optimal
    from tasking_opt.solvers.base import target_best, trivial_bound
    from tasking_opt.solvers.heuristics.greedy import greedy_plan
    from tasking_opt.solvers.paths.lagrangian import Multipliers

    inst = random_instance(80, horizon=86400.0, seed=1)[0]
    tb = trivial_bound(inst, "expected")
    tgt = inst.collects.target.astype(np.int64)
    w = collect_weight(inst, "expected")

    def no_proof(instance, w, lower, time_limit, ng_time=0.0, deadline=None):
        return Multipliers(target_best(tgt, w, instance.num_targets), tb,
                           np.zeros(0, dtype=np.int64), 0.0, 0)

    monkeypatch.setattr(direct, "lagrangian_dual", no_proof)
    monkeypatch.setattr(direct, "COLGEN_MAX_COLLECTS", 0)  # nor its dual
    monkeypatch.setattr(direct, "ROOT_S_PER_NONZERO", 1e6)
    if by == "kicks":
        monkeypatch.setattr(direct, "TARGET_MOVE_REGIONS", ())
    poor = greedy_plan(inst)
    poor = type(poor)(poor.collects[5:])  # five targets short
    assert w[poor.collects].sum() < tb - 1.0
    res = solve(inst, solver="milp", method="direct", threads=1,
                time_limit=20, initial_plan=poor)
    assert res.details.get("kicks", False) is (by == "kicks")
    assert (res.details["target_moves"] > 0) is (by == "target_moves")
    assert is_feasible(res.plan, inst)
    assert res.objective == pytest.approx(tb)
    assert res.status is SolutionStatus.OPTIMAL
    assert res.termination is Termination.OPTIMAL
    assert res.runtime < 15  # the kicks stopped at the bound


def test_a_real_split_has_no_giant_component(split_day):
    # split_day: 23 components, but one holds 265 of the 300 targets: it
    # is solved like one MILP (warm start, the usual polish); a sparser
    # day of 150 targets splits for real (largest 68 of 150)
    assert not direct.real_split(split_day, target_components(split_day))
    sparse = random_instance(150, horizon=86400.0, seed=0)[0]
    assert direct.real_split(sparse, target_components(sparse))


def test_cold_first_runs_keep_the_warm_start_as_floor():
    # a real split: HiGHS starts each component without the warm start,
    # and still the plan is optimal and never below the given start
    sparse = random_instance(150, horizon=86400.0, seed=0)[0]
    w = collect_weight(sparse, "expected")
    from tasking_opt.solvers.heuristics.greedy import greedy_plan

    start = greedy_plan(sparse)
    res = solve(sparse, solver="milp", method="direct", gap=0.0, threads=1,
                initial_plan=start)
    one = solve(sparse, solver="milp", method="direct", gap=0.0, threads=1,
                components=False)
    assert res.objective >= w[start.collects].sum() - 1e-9
    assert res.objective == pytest.approx(one.objective, abs=1e-6)
    assert is_feasible(res.plan, sparse)


def test_unfit_targets_are_those_of_components_too_big_for_the_budget():
    sparse = random_instance(150, horizon=86400.0, seed=0)[0]
    n, label, pairs = target_components(sparse)
    assert unfit_targets(sparse, label, n, pairs, 1e-5, 1e9) is None
    every = unfit_targets(sparse, label, n, pairs, 1e-5, 0.0)
    have = np.bincount(sparse.collects.target,
                       minlength=sparse.num_targets) > 0
    assert (every == have).all()
    # a budget between the sizes: the biggest component only
    collects = np.bincount(label[sparse.collects.target], minlength=n)
    big = int(np.argmax(1.6 * pairs + collects))
    need = 1e-5 * (1.6 * pairs + collects)
    some = unfit_targets(sparse, label, n, pairs, 1e-5,
                         float(np.sort(need)[-2]))
    assert (some == (label == big)).all()


def test_components_side_by_side_with_two_threads():
    # 400 targets over a day: two components left to MILPs, which two
    # threads run side by side
    sparse = random_instance(400, horizon=86400.0, seed=0)[0]
    one = solve(sparse, solver="milp", method="direct", gap=0.0, threads=1)
    two = solve(sparse, solver="milp", method="direct", gap=0.0, threads=2)
    assert two.status is SolutionStatus.OPTIMAL
    assert two.objective == pytest.approx(one.objective, abs=1e-6)
    assert is_feasible(two.plan, sparse)
    assert two.details["components_by_milp"] >= 2


def test_no_time_limit_solves_every_component_to_the_end(split_day):
    # the share kept back for target moves is a share of a finite limit:
    # without one, every component's MILP runs to its proof
    res = solve(split_day, solver="milp", threads=1)
    assert res.termination == Termination.OPTIMAL
    assert "target_moves" not in res.details
    assert all(r["termination"] == "optimal"
               for r in res.details["component_runs"])


@pytest.mark.parametrize("cold_first", [True, False])
def test_solve_components_reaches_the_one_milp_optimum(cold_first):
    # the public entry with its settings object: warm or cold first runs,
    # no time limit, every component's MILP proven
    from tasking_opt.solvers.base import Timer
    from tasking_opt.solvers.heuristics.greedy import greedy_plan
    from tasking_opt.solvers.milp.methods.components import (
        ComponentSettings,
        solve_components,
    )
    from tasking_opt.solvers.milp.options import HighsSettings

    sparse = random_instance(150, horizon=86400.0, seed=0)[0]
    w = collect_weight(sparse, "expected")
    one = solve(sparse, solver="milp", method="direct", gap=0.0, threads=1,
                components=False)
    settings = ComponentSettings("clique", "expected",
                                 HighsSettings(gap=0.0, threads=1), 0.0,
                                 cold_first=cold_first)
    start = greedy_plan(sparse)
    co = solve_components(sparse, target_components(sparse), w, start,
                          settings, Timer())
    assert co.termination is Termination.OPTIMAL
    assert float(w[co.plan.collects].sum()) == pytest.approx(
        one.objective, abs=1e-6)
    assert co.bound == pytest.approx(one.objective, abs=1e-6)
    assert not co.open_targets.any()
    assert is_feasible(co.plan, sparse)
    assert co.details["components_by_milp"] >= 1
