"""The decompositions' shared state: candidates and subproblems."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.evaluate import is_feasible
from tasking_opt.plan import Plan
from tasking_opt.solvers.heuristics.greedy import greedy_plan
from tasking_opt.solvers.milp.methods.day import MIN_BLOCK_S, Day
from tasking_opt.solvers.milp.options import HighsSettings


@pytest.fixture(scope="module")
def day():
    inst, _ = random_instance(80, horizon=4 * 3600.0, seed=1)
    return Day(inst, "expected", "clique", HighsSettings(threads=1))


def test_candidates_fit_between_their_neighbours(day):
    inst = day.inst
    plan = greedy_plan(inst).collects
    prev, nxt = int(plan[3]), int(plan[8])
    t0, t1 = float(day.start[plan[4]]), float(day.start[plan[7]])
    taken = np.zeros(inst.num_targets, dtype=bool)
    taken[inst.collects.target[plan[:4]]] = True
    idx = day.candidates(t0, t1, taken, prev, nxt)
    assert idx.size and (np.diff(idx) > 0).all()
    s = inst.collects.start[idx]
    assert ((s >= t0) & (s < t1)).all()
    assert not taken[inst.collects.target[idx]].any()
    assert inst.may_follow(prev, idx).all()
    assert inst.may_follow(idx, nxt).all()


@pytest.mark.parametrize("formulation", [None, "pairwise", "flow"])
def test_subproblem_never_worse_than_its_start(day, formulation):
    inst = day.inst
    plan = greedy_plan(inst).collects
    taken = np.zeros(inst.num_targets, dtype=bool)
    idx = day.candidates(float(day.s_sorted[0]), float(day.s_sorted[-1]) + 1,
                         taken, -1, -1)
    warm = plan[np.isin(plan, idx)]
    before = day.subsolves
    got = day.solve_sub(idx, warm, 20.0, formulation)
    assert day.subsolves == before + 1
    assert is_feasible(Plan(got), inst)
    assert day.w[got].sum() >= day.w[warm].sum() - 1e-9
    # nothing to choose from: nothing solved
    empty = day.solve_sub(np.zeros(0, dtype=np.int64), warm, 1.0)
    assert empty.size == 0 and day.subsolves == before + 1


def test_block_lengths_follow_the_density(day):
    long = day.block_length(1e9, collects=50)
    assert 60.0 <= long < 1e9
    assert day.block_length(100.0) == 100.0  # 4,000 collects fit
    t = float(day.s_sorted[0])
    local = day.local_length(t, 1e9, collects=10)
    assert MIN_BLOCK_S <= local <= float(day.s_sorted[10]) - t + 1e-9
    # near the day's end fewer collects are left: the block stays whole
    assert day.local_length(float(day.s_sorted[-2]), 500.0) == 500.0
