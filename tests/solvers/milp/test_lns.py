"""Window LNS and the ``lns`` method: windows, growth, options."""

from __future__ import annotations

import pytest

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.evaluate import is_feasible, score
from tasking_opt.exceptions import SolverError
from tasking_opt.plan import Plan
from tasking_opt.solvers import make_params, solve
from tasking_opt.solvers.base import Timer
from tasking_opt.solvers.heuristics.greedy import greedy_plan
from tasking_opt.solvers.milp.methods import fixing
from tasking_opt.solvers.milp.methods import lns as lns_method
from tasking_opt.solvers.milp.methods.day import Day
from tasking_opt.solvers.milp.methods.lns import lns
from tasking_opt.solvers.milp.options import (
    LNS_GROWTH,
    HighsSettings,
    LnsOptions,
    MilpOptions,
)


def _window_spy(inst):
    """A day whose subproblems are recorded as (collects, limit)."""
    day = Day(inst, "expected", "clique", HighsSettings(threads=1))
    seen = []
    real = day.solve_sub

    def spy(idx, warm, time_limit, formulation=None):
        seen.append((idx.size, time_limit))
        return real(idx, warm, time_limit, formulation)

    day.solve_sub = spy
    return day, seen


def _subproblem_spy(monkeypatch):
    """Record every subproblem of every day as (formulation, collects,
    limit); the ng stage of lagrangian-fixing gets a tenth of the time
    left, so the windows get the rest."""
    seen = []
    real = Day.solve_sub

    def spy(self, idx, warm, time_limit, formulation=None):
        seen.append((formulation or self.formulation, idx.size, time_limit))
        return real(self, idx, warm, time_limit, formulation)

    monkeypatch.setattr(Day, "solve_sub", spy)
    monkeypatch.setattr(fixing, "NG_SHARE", 0.1)
    return seen


def test_lns_windows_hold_at_most_their_collects_and_time():
    inst, _ = random_instance(200, horizon=6 * 3600.0, seed=2)
    day, seen = _window_spy(inst)
    plan = greedy_plan(inst).collects
    opts = LnsOptions("clique", collects=150, time=0.5, block=2 * 5700.0)
    new, _ = lns(day, plan, opts, Timer(60.0), 20.0, 0)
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
    inst, _ = random_instance(60, horizon=2 * 3600.0, seed=4)
    day, seen = _window_spy(inst)
    plan = greedy_plan(inst).collects
    timer = Timer(300.0)
    opts = LnsOptions("clique", collects=20, time=0.5, block=2 * 5700.0)
    new, passes = lns(day, plan, opts, timer, 300.0, 0)
    assert is_feasible(Plan(new), inst)
    # 20 -> 40 -> 80 collects: one pass at each size after the first
    assert passes >= 4
    # it ended by itself, long before the deadline
    assert timer.elapsed < 150.0
    assert max(t for _, t in seen) == pytest.approx(0.5 * LNS_GROWTH)
    assert 20 < max(k for k, _ in seen) <= 20 * LNS_GROWTH


def test_lns_growth_is_an_option():
    # growth 1: the first local optimum ends the search, windows never grow
    inst, _ = random_instance(60, horizon=2 * 3600.0, seed=4)
    day, seen = _window_spy(inst)
    plan = greedy_plan(inst).collects
    opts = LnsOptions("clique", collects=20, time=0.5, growth=1)
    new, passes = lns(day, plan, opts, Timer(300.0), 300.0, 0)
    assert is_feasible(Plan(new), inst)
    assert passes >= 2
    assert max(k for k, _ in seen) <= 20
    assert max(t for _, t in seen) <= 0.5


@pytest.mark.parametrize("method", ["lns", "lagrangian-fixing"])
def test_lns_options_reach_the_windows(monkeypatch, method):
    seen = _subproblem_spy(monkeypatch)
    inst, _ = random_instance(200, horizon=6 * 3600.0, seed=2)
    # a start and no bound stage: the time goes to the windows, even on
    # a loaded machine
    res = solve(inst, solver="milp", method=method, threads=1,
                time_limit=8.0, lns_formulation="flow", lns_collects=150,
                lns_time=0.5, fix_collects=50, fix_iterations=20,
                bound="none", initial_plan=greedy_plan(inst))
    assert is_feasible(res.plan, inst)
    assert seen and {f for f, _, _ in seen} == {"flow"}
    assert seen[0][1] <= 150
    assert seen[0][2] <= 0.5
    assert max(k for _, k, _ in seen) <= 150 * LNS_GROWTH


@pytest.mark.parametrize("method, form, limit", [
    ("lns", "flow", 10.0), ("lagrangian-fixing", "clique", 2.0),
])
def test_lns_windows_default_by_method(monkeypatch, method, form, limit):
    seen = _subproblem_spy(monkeypatch)
    inst, _ = random_instance(200, horizon=6 * 3600.0, seed=2)
    res = solve(inst, solver="milp", method=method, threads=1,
                time_limit=15.0, fix_collects=50, fix_iterations=20,
                bound="none", initial_plan=greedy_plan(inst))
    assert is_feasible(res.plan, inst)
    assert seen and {f for f, _, _ in seen} == {form}
    assert seen[0][2] == pytest.approx(limit)


def test_lns_from_a_warm_start_skips_the_rolling_horizon(monkeypatch):
    calls = []
    real = lns_method.rolling_horizon

    def spy(*args):
        calls.append(1)
        return real(*args)

    monkeypatch.setattr(lns_method, "rolling_horizon", spy)
    inst, _ = random_instance(120, horizon=4 * 3600.0, seed=6)
    opts = MilpOptions.from_params(
        make_params("milp", threads=1, time_limit=3.0, method="lns"))
    start = greedy_plan(inst)
    dec = lns_method.solve_decomposed(inst, opts, start, Timer(3.0))
    assert calls == []
    assert is_feasible(dec.plan, inst)
    assert (score(dec.plan, inst).expected
            >= score(start, inst).expected - 1e-9)
    assert dec.details["lns_passes"] >= 1
    lns_method.solve_decomposed(inst, opts, None, Timer(3.0))
    assert calls == [1]


@pytest.mark.parametrize("opt, value", [
    ("lns_collects", 0), ("lns_time", -1.0), ("lns_formulation", "tree"),
])
def test_bad_lns_options_are_refused(opt, value):
    inst, _ = random_instance(20, horizon=3600.0, seed=0)
    with pytest.raises(SolverError, match=opt):
        solve(inst, solver="milp", **{opt: value})
