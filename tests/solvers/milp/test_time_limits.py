"""The milp family keeps its time limits and never answers below its start.

Each test is named after a defect of issue 19 or 26: runs past the limit
(HiGHS's presolve, cvxpy's build, the fixing stages, the capture model of
the robust objectives), runs given up at their deadline that went on
using a core, empty plans from cvxpy, a bound of 0 taken from a HiGHS run
that ended in an unknown state, and milp-cvxpy refusing big days with its
defaults.
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import numpy as np
import pytest

from tasking_opt.cli import main
from tasking_opt.engine.synthetic import random_instance
from tasking_opt.evaluate import is_feasible
from tasking_opt.solvers import make_params, solve
from tasking_opt.solvers.base import SolutionStatus, Termination, collect_weights
from tasking_opt.solvers.heuristics.greedy import greedy_plan
from tasking_opt.solvers.milp.backends import cvxpy as cvxpy_backend
from tasking_opt.solvers.milp.backends.cvxpy import cvxpy_status
from tasking_opt.solvers.milp.backends.highs import (
    HighsOutcome,
    run_by,
    running_runs,
    stop_runs,
    valid_bound,
)
from tasking_opt.solvers.milp.methods import components, direct, robust
from tasking_opt.solvers.milp.options import MilpOptions


def _value(res, inst, kind="expected"):
    return float(collect_weights(inst, kind)[res.plan.collects].sum())


def test_uninterruptible_call_does_not_hold_the_caller_past_its_deadline():
    # HiGHS's presolve calls no callback: the caller stops waiting
    t0 = time.monotonic()
    finished, value = run_by(lambda: time.sleep(5.0) or 1, t0 + 0.2)
    assert not finished and value is None
    assert time.monotonic() - t0 < 2.0
    assert run_by(lambda: 7, time.monotonic() + 5.0) == (True, 7)


def _wait_for_runs(seconds: float) -> int:
    end = time.monotonic() + seconds
    while running_runs() and time.monotonic() < end:
        time.sleep(0.02)
    return running_runs()


def test_run_given_up_at_its_deadline_stops_instead_of_using_a_core():
    # cvxpy's build went on for minutes after its caller had given up
    reached_end = threading.Event()
    stopped = threading.Event()

    def busy() -> int:
        end = time.monotonic() + 30.0
        while time.monotonic() < end:  # Python work, as a model build
            sum(range(1000))
        reached_end.set()
        return 1

    finished, value = run_by(busy, time.monotonic() + 0.1, stopped.set)
    assert not finished and value is None
    assert stopped.is_set()  # the run's own stop was called
    assert _wait_for_runs(10.0) == 0
    assert not reached_end.is_set()


def test_stop_runs_ends_every_run_left_running():
    # a process exiting with a solver thread inside the engine aborted
    # ("terminate called without an active exception")
    release = threading.Event()
    finished, _ = run_by(lambda: release.wait(60.0), time.monotonic() - 1.0,
                         release.set)
    assert not finished
    assert stop_runs(wait=10.0) == 0
    assert running_runs() == 0


def test_process_with_a_highs_run_left_running_exits_cleanly():
    # a compare worker printed "terminate called without an active
    # exception" at exit: runs still going are stopped and joined first
    code = (
        "import time, threading\n"
        "from tasking_opt.engine.synthetic import random_instance\n"
        "from tasking_opt.solvers.milp.formulations.build import build\n"
        "from tasking_opt.solvers.milp.backends import highs as hb\n"
        "inst, _ = random_instance(120, horizon=7200, seed=2, "
        "reward='random')\n"
        "h = hb.load_model(build(inst, 'pairwise', 'expected').model)\n"
        "stop = threading.Event()\n"
        "hb.guard_clock(h, time.monotonic() + 1e9, stop)\n"
        "print(hb.run_by(h.run, time.monotonic() - 1.0, stop.set)[0])\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "False"
    assert "terminate" not in done.stderr


def _robust_day():
    return random_instance(40, horizon=3 * 3600.0, seed=3)[0]


@pytest.mark.parametrize("constant,why", [
    ("CAPTURE_BUILD_S_PER_COLLECT", "not built"),
    ("SETUP_S_PER_NONZERO", "built, not solved"),
])
def test_capture_model_that_cannot_run_in_the_time_left_is_not_started(
        monkeypatch, constant, why):
    # the capture model's build and HiGHS's set-up of it ran 7 s past a
    # 5-s limit: a stage whose estimate exceeds the time left is skipped
    inst = _robust_day()
    # the whole-day capture model (on a day that splits, cvar runs by
    # scenario subsets first)
    kw = {"solver": "milp", "threads": 1, "time_limit": 30.0,
          "objective": "cvar", "max_collects_per_target": 2,
          "components": False}
    full = solve(inst, **kw)
    if constant == "CAPTURE_BUILD_S_PER_COLLECT":
        monkeypatch.setattr(robust, constant, 1e3)
    else:
        monkeypatch.setattr(robust, constant,
                            dict.fromkeys(robust.SETUP_S_PER_NONZERO, 1e3))
    res = solve(inst, **kw)
    assert res.details["capture_model"].startswith(why)
    assert "capture_model" not in full.details
    assert is_feasible(res.plan, inst).ok and len(res.plan) > 0
    assert res.objective <= full.objective + 1e-9
    assert res.bound is not None and res.bound >= res.objective - 1e-9
    assert res.termination in (Termination.TIME_LIMIT, Termination.OPTIMAL)


def test_unknown_termination_gives_no_bound():
    # HiGHS ended UNKNOWN with a dual bound of 0.0: not a bound
    assert valid_bound(Termination.UNKNOWN, 0.0, 12.0) is None
    assert valid_bound(Termination.ERROR, 20.0, 12.0) is None
    assert valid_bound(Termination.TIME_LIMIT, 0.0, 12.0) is None
    assert valid_bound(Termination.TIME_LIMIT, 20.0, 12.0) == 20.0


def test_component_bound_below_its_plan_is_not_taken(monkeypatch):
    # a component run that hands back a bound below the part's warm start
    # made the part "optimal" with bound < objective
    def bad_run(engine, model, highs, time_limit, warm=None):
        return HighsOutcome(Termination.TIME_LIMIT, SolutionStatus.NONE,
                            None, None, 0.0, 0.01, {})

    monkeypatch.setattr(components, "solve_model", bad_run)
    # column generation would prove the day before any component's run
    monkeypatch.setattr(direct, "COLGEN_MAX_COLLECTS", 0)
    inst, _ = random_instance(60, horizon=86400.0, seed=0, reward="random")
    res = solve(inst, solver="milp", method="direct", threads=1,
                time_limit=5.0)
    assert res.details["components_by_milp"] > 0
    assert res.bound is None or res.bound >= res.objective - 1e-6
    assert res.termination != Termination.OPTIMAL or (
        res.bound is not None and res.bound <= res.objective + 1e-6)


def test_component_run_ending_unknown_is_not_optimal(monkeypatch):
    # HiGHS ended UNKNOWN with a dual bound of 0.0 (threads=2, day of 300
    # targets): the part was called optimal with bound < objective; with
    # no limit the part gets one more run, then keeps its plan
    calls = []

    def unknown(engine, model, highs, time_limit, warm=None):
        calls.append(1)
        return HighsOutcome(Termination.UNKNOWN, SolutionStatus.NONE, None,
                            None, None, 0.01, {})

    monkeypatch.setattr(components, "solve_model", unknown)
    monkeypatch.setattr(direct, "COLGEN_MAX_COLLECTS", 0)
    inst, _ = random_instance(60, horizon=86400.0, seed=0, reward="random")
    res = solve(inst, solver="milp", method="direct", threads=1)
    assert res.termination != Termination.OPTIMAL
    assert res.bound is None or res.bound >= res.objective - 1e-6
    assert 0 < len(calls) <= 2 * res.details["components_by_milp"]


def test_cvxpy_inaccurate_status_is_not_called_optimal():
    assert cvxpy_status("optimal_inaccurate") == Termination.UNKNOWN
    assert cvxpy_status("user_limit") == Termination.TIME_LIMIT
    assert cvxpy_status("solver_error") == Termination.UNKNOWN
    assert cvxpy_status("optimal") == Termination.OPTIMAL


def test_cvxpy_empty_answer_falls_back_to_the_warm_start(monkeypatch):
    # cvxpy said "feasible" with an all-zero vector: 0 collects, objective 0
    def empty(model, settings, time_limit=float("inf")):
        return HighsOutcome(Termination.UNKNOWN, SolutionStatus.FEASIBLE,
                            np.zeros(model.num_cols), 0.0, None, 0.01,
                            {"cvxpy_status": "optimal_inaccurate"})

    monkeypatch.setattr(cvxpy_backend, "solve_cvxpy", empty)
    inst, _ = random_instance(30, horizon=1800.0, seed=0, reward="random")
    res = solve(inst, solver="milp-cvxpy", threads=1, time_limit=10.0)
    greedy = float(collect_weights(inst, "expected")[
        greedy_plan(inst).collects].sum())
    assert len(res.plan.collects) > 0
    assert _value(res, inst) >= greedy - 1e-9
    assert res.termination != Termination.OPTIMAL
    assert res.status == SolutionStatus.FEASIBLE


def test_milp_cvxpy_defaults_handle_a_big_day():
    # "method 'lns' needs frontend 'highs', got 'cvxpy'" on 66,000 collects
    o = MilpOptions.from_params(make_params("milp-cvxpy"), "cvxpy", 66_000)
    assert o.method == "direct"


def test_solvers_list_says_what_milp_cvxpy_does_with_big_days(capsys):
    assert main(["solvers", "-l"]) == 0
    out = capsys.readouterr().out
    assert "other front ends: always direct" in out


def test_fixing_with_no_time_for_its_stages_returns_the_warm_start():
    # milp-fixing ran 221 s for a 1-s limit: each stage now checks the
    # clock first, and the answer is the start with a valid bound
    inst, _ = random_instance(100, horizon=6 * 3600.0, seed=2)
    t0 = time.perf_counter()
    res = solve(inst, solver="milp-fixing", threads=1, time_limit=0.01)
    assert time.perf_counter() - t0 < 5.0
    assert res.bound is not None and res.bound >= res.objective - 1e-6
    assert is_feasible(res.plan, inst).ok and len(res.plan.collects) > 0
    if res.termination == Termination.OPTIMAL:
        # a fast machine's warm start meets the trivial bound (99.9): the
        # stages are skipped for that reason instead
        assert res.objective == pytest.approx(res.bound)
    else:
        assert res.termination == Termination.TIME_LIMIT
        assert res.details["stopped_before"] == "multipliers"


@pytest.mark.slow
@pytest.mark.parametrize("solver,limit", [
    ("milp", 10.0), ("milp-fixing", 10.0), ("milp-cvxpy", 10.0)])
def test_milp_family_returns_by_its_limit_on_a_dense_day(solver, limit):
    # random_instance(200, horizon=7200, seed=2, reward="random"): HiGHS's
    # presolve of the whole day runs for minutes past any limit
    inst, _ = random_instance(200, horizon=7200.0, seed=2, reward="random")
    t0 = time.perf_counter()
    res = solve(inst, solver=solver, threads=1, time_limit=limit)
    wall = time.perf_counter() - t0
    assert wall <= limit + 5.0, wall  # loose: the machine is shared
    greedy = float(collect_weights(inst, "expected")[
        greedy_plan(inst).collects].sum())
    assert _value(res, inst) >= greedy - 1e-9
    assert res.bound is None or res.bound >= res.objective - 1e-6


@pytest.mark.slow
def test_milp_cvxpy_answers_no_empty_plan_on_a_short_dense_day():
    # a 60-target, 30-minute day: 0 collects, objective 0, "feasible",
    # after 95 s for a 5-s limit
    inst, _ = random_instance(60, horizon=1800.0, seed=0, reward="random")
    t0 = time.perf_counter()
    res = solve(inst, solver="milp-cvxpy", threads=1, time_limit=5.0)
    assert time.perf_counter() - t0 <= 10.0
    greedy = float(collect_weights(inst, "expected")[
        greedy_plan(inst).collects].sum())
    assert len(res.plan.collects) > 0
    assert _value(res, inst) >= greedy - 1e-9


# -- fleet days (issue 27): the stages that read no clock ------------------


def test_warm_start_with_its_clock_spent_skips_the_chain(monkeypatch):
    # two greedy passes and the chain DP ran 28 s on the 736,373-collect
    # fleet day with a 20-s limit: with no time left the chain is not run
    from tasking_opt.solvers.base import Timer
    from tasking_opt.solvers.heuristics import warm_start

    def no_chain(*args, **kwargs):
        raise AssertionError("the chain DP ran with no time left")

    inst, _ = random_instance(30, horizon=1800.0, seed=0, reward="random")
    w = collect_weights(inst, "expected")
    # (the greedy plans first: the compiled code loaded before the clock)
    best = max(float(w[greedy_plan(inst, r).collects].sum())
               for r in ("earliest", "probability"))
    monkeypatch.setattr(warm_start, "PathValues", no_chain)
    plan = warm_start.heuristic_plan(inst, "expected", timer=Timer(1e-9))
    assert float(w[plan.collects].sum()) == pytest.approx(best)
    with pytest.raises(AssertionError, match="chain DP"):
        warm_start.heuristic_plan(inst, "expected", timer=Timer(600.0))


def test_fixing_start_at_the_trivial_bound_is_proven_at_once():
    # the fleet study's 1000-m day: the warm start images every target at
    # p = 1 (the trivial bound), and the subgradient and ng stages ran
    # 25 s more (122 s in all on a loaded machine, limit 30 s) to prove it
    from tasking_opt.engine.synthetic import chain_instance

    inst = chain_instance(6)
    res = solve(inst, solver="milp-fixing", threads=1, time_limit=60.0)
    assert res.termination == Termination.OPTIMAL
    assert res.details["subgradient_iterations"] == 0
    assert "path_build_s" not in res.details
    assert res.objective == pytest.approx(res.bound)


def test_whole_day_model_too_big_to_build_in_time_is_not_built(monkeypatch):
    # the clique model of the 736,373-collect fleet day (75.8 million
    # transition entries) took more than 8 minutes and 22 GB to build,
    # where the estimate per collect said 74 s: milp-cvxpy was killed
    from tasking_opt.solvers.milp.methods import direct

    inst, _ = random_instance(60, horizon=1800.0, seed=0, reward="random")
    monkeypatch.setattr(direct, "BUILD_S_PER_ENTRY", 1e3)
    res = solve(inst, solver="milp-cvxpy", threads=1, time_limit=10.0)
    assert res.details["highs_skipped"] is True
    assert "build_s" not in res.details
    assert is_feasible(res.plan, inst).ok
    monkeypatch.undo()
    assert "build_s" in solve(inst, solver="milp-cvxpy", threads=1,
                              time_limit=10.0).details


@pytest.mark.parametrize("method,key", [("lns", "bound_iterations"),
                                        ("direct", "lagrangian_iterations")])
def test_lagrangian_stage_without_time_for_its_paths_is_skipped(
        monkeypatch, method, key):
    # the path values are built before the first step's clock check
    # (1-3 s on the fleet day)
    from tasking_opt.solvers.base import trivial_bound
    from tasking_opt.solvers.milp.methods import direct, lns

    inst, _ = random_instance(60, horizon=1800.0, seed=0, reward="random")
    monkeypatch.setattr(lns, "PATH_S_PER_COLLECT", 1e3)
    monkeypatch.setattr(direct, "PATH_S_PER_COLLECT", 1e3)
    res = solve(inst, solver="milp", method=method, components=False,
                threads=1, time_limit=5.0)
    assert res.details[key] == 0
    trivial = trivial_bound(inst, "expected")
    if method == "lns":
        assert res.bound == pytest.approx(trivial)
    else:  # HiGHS's bound, or the trivial one
        assert res.details["lagrangian_bound"] == pytest.approx(trivial)
    assert is_feasible(res.plan, inst).ok
