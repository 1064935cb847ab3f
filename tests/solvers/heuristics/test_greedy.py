"""The greedy rules: objective labels and the scenario rule's clock."""

from __future__ import annotations

import time

import pytest

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.evaluate import is_feasible
from tasking_opt.plan import Plan
from tasking_opt.solvers import solve
from tasking_opt.solvers.heuristics.backups import insert_backups
from tasking_opt.solvers.heuristics.greedy import (
    greedy_completion,
    scenario_greedy,
)


def _day():
    return random_instance(60, horizon=4 * 3600.0, seed=5)[0]


@pytest.mark.parametrize("opts,kind", [
    ({"rule": "scenario"}, "scenario"),
    ({"rule": "scenario", "max_collects_per_target": 2}, "scenario"),
    ({"rule": "scenario", "objective": "expected"}, "expected"),
    ({"rule": "probability"}, "expected"),
    ({}, "expected"),
])
def test_greedy_labels_its_objective_by_its_rule(opts, kind):
    # rule=scenario reported its objective as "expected"
    res = solve(_day(), solver="greedy", **opts)
    assert res.objective_kind == kind
    assert res.plan.max_collects_per_target == opts.get(
        "max_collects_per_target", 1)


def test_scenario_greedy_past_its_deadline_completes_the_day():
    # the scenario rule ran 2.8 s past a 2-s limit on a K = 100 day
    inst = _day()
    cut = scenario_greedy(inst, 60.0, 2, deadline=time.monotonic() - 1.0)
    assert is_feasible(cut, inst).ok
    assert cut.max_collects_per_target == 2
    assert cut.collects.tolist() == greedy_completion(
        inst, []).collects.tolist()
    full = scenario_greedy(inst, 60.0, 2, deadline=time.monotonic() + 60.0)
    assert full.collects.tolist() == scenario_greedy(
        inst, 60.0, 2).collects.tolist()


def test_backup_insertion_past_its_deadline_keeps_the_plan():
    inst = _day()
    plan = scenario_greedy(inst, 60.0, 1)
    late = insert_backups(inst, plan, 2, "scenario",
                          deadline=time.monotonic() - 1.0)
    assert sorted(late.collects.tolist()) == sorted(plan.collects.tolist())
    assert is_feasible(Plan(late.collects, max_collects_per_target=2),
                       inst).ok


def test_scenario_rule_cut_by_its_clock_reports_the_time_limit():
    # a run cut by its clock reported termination "heuristic", as if the
    # scenario rule had planned the whole day
    inst = _day()
    cut = solve(inst, solver="greedy", rule="scenario",
                max_collects_per_target=2, time_limit=1e-9)
    assert cut.termination.value == "time_limit"
    assert cut.plan.collects.tolist() == greedy_completion(
        inst, []).collects.tolist()
    roomy = solve(inst, solver="greedy", rule="scenario",
                  max_collects_per_target=2, time_limit=600.0)
    assert roomy.termination.value == "heuristic"
    assert roomy.plan.collects.tolist() == scenario_greedy(
        inst, 60.0, 2).collects.tolist()
