"""Target LNS: moving targets between passes, putting left-out ones in."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.evaluate import is_feasible
from tasking_opt.plan import Plan
from tasking_opt.solvers import solve
from tasking_opt.solvers.base import Termination, Timer, collect_weights
from tasking_opt.solvers.heuristics.greedy import greedy_plan
from tasking_opt.solvers.milp.methods import target_moves
from tasking_opt.solvers.milp.methods.day import Day
from tasking_opt.solvers.milp.methods.target_moves import (
    merged_regions,
    target_lns,
    target_lns_pass,
)
from tasking_opt.solvers.milp.options import HighsSettings


def _day(inst):
    return Day(inst, "expected", "clique", HighsSettings(threads=1))


def _optimum_without_one(inst):
    """The exact plan, and that plan with one target left out whose slot
    stays free (so putting it back is always feasible)."""
    res = solve(inst, solver="milp", time_limit=60, threads=1)
    assert res.termination == Termination.OPTIMAL
    plan = np.asarray(res.plan.collects, dtype=np.int64)
    w = collect_weights(inst, "expected")
    drop = int(np.argmax(w[plan]))
    return res, plan, np.delete(plan, drop), int(inst.collects.target[
        plan[drop]])


def test_target_lns_regions_stay_local_on_multi_pass_targets(monkeypatch):
    # a day where targets have their best collects on several passes:
    # each neighbourhood is the planned collect's region plus the region
    # of ONE window of best collects, never a span over several passes
    inst, _ = random_instance(150, horizon=86400.0, seed=3)
    day = _day(inst)
    seen = []
    real = day.solve_sub

    def spy(idx, warm, time_limit, formulation=None):
        seen.append(idx.copy())
        return real(idx, warm, time_limit, formulation)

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


def test_target_lns_puts_a_left_out_target_back():
    inst, _ = random_instance(60, horizon=3 * 3600.0, seed=5)
    res, _, plan, t = _optimum_without_one(inst)
    day = _day(inst)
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
    # a crowded day: left-out targets whose slot is taken; a failed
    # neighbourhood is retried with regions around the other windows of
    # the targets planned next to it
    inst, _ = random_instance(150, horizon=6 * 3600.0, seed=2)
    day = _day(inst)
    plan = greedy_plan(inst).collects
    calls = []
    real = target_moves.merged_regions

    def spy(regs, gap):
        out = real(regs, gap)
        calls.append(len(out))
        return out

    monkeypatch.setattr(target_moves, "merged_regions", spy)
    new, _ = target_lns_pass(day, plan, Timer(60.0), 60.0, 150, 1.0)
    assert is_feasible(Plan(new), inst)
    assert day.w[new].sum() >= day.w[plan].sum() - 1e-9
    assert max(calls) > 2  # some retry spanned more than two regions
    calls.clear()
    target_lns_pass(day, plan, Timer(60.0), 60.0, 150, 1.0, chain=False)
    assert max(calls) <= 2


def test_target_lns_stops_at_a_known_bound():
    inst, _ = random_instance(60, horizon=3 * 3600.0, seed=5)
    res, _, plan, _ = _optimum_without_one(inst)
    day = _day(inst)
    solved = []
    real = day.solve_sub
    day.solve_sub = lambda *a, **k: solved.append(1) or real(*a, **k)
    new, _ = target_lns(day, plan, Timer(60.0), 60.0, sizes=(150, 300),
                        sub_time=2.0, stop_at=res.objective)
    assert day.w[new].sum() == pytest.approx(res.objective, abs=1e-6)
    assert len(solved) == 1  # the first move met the bound: no more


def test_merged_regions_join_only_close_ones():
    assert merged_regions([], 1.0) == []
    assert merged_regions([(5.0, 6.0), (0.0, 1.0)], 1.0) == [
        (0.0, 1.0), (5.0, 6.0)]
    # 1.5 s apart with a 2-s gap: one region, the wider end kept
    assert merged_regions([(0.0, 10.0), (11.5, 12.0), (2.0, 3.0)], 2.0) == [
        (0.0, 12.0)]
