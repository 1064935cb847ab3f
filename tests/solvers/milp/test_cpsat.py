"""CP-SAT: the model translation, exactness against HiGHS, the bound with
rounded costs, hints, statuses, and CP-SAT as the engine of the milp
methods' sub-problems."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.evaluate import is_feasible
from tasking_opt.exceptions import SolverError
from tasking_opt.plan import Plan
from tasking_opt.solvers import get_solver, make_params, solve
from tasking_opt.solvers.base import SolutionStatus, Termination
from tasking_opt.solvers.milp.backends.cpsat import (
    exact_multiplier,
    solve_cpsat,
    to_cpsat,
)
from tasking_opt.solvers.milp.backends.highs import solve_highs
from tasking_opt.solvers.milp.backends.select import pick_engine, solve_model
from tasking_opt.solvers.milp.formulations.build import FORMULATIONS, build
from tasking_opt.solvers.milp.formulations.model import LinearModel
from tasking_opt.solvers.milp.methods.day import Day
from tasking_opt.solvers.milp.options import HighsSettings

from ...helpers import tiny_instance

pytest.importorskip("ortools")


@pytest.mark.parametrize("formulation", FORMULATIONS)
@pytest.mark.parametrize("objective", ["nominal", "expected", "scenario"])
def test_cpsat_optimum_equals_highs(formulation, objective):
    inst = tiny_instance(8, 1)
    b = build(inst, formulation, objective)
    ref = solve_highs(b.model, threads=1, gap=0.0)
    out = solve_cpsat(b.model, threads=1, gap=0.0)
    assert out.termination is Termination.OPTIMAL
    assert out.status is SolutionStatus.OPTIMAL
    assert out.objective == pytest.approx(ref.objective, abs=1e-6)
    assert out.bound == pytest.approx(ref.objective, abs=1e-6)
    assert is_feasible(b.plan(out.values), inst).ok


def test_target_and_clique_rows_become_at_most_one():
    inst = tiny_instance(8, 1)
    b = build(inst, "clique", "expected")
    cm = to_cpsat(b.model)
    # every row of the clique model packs 0/1 collects
    assert cm.linear == 0
    assert 0 < cm.at_most_one <= b.model.num_rows
    flow = to_cpsat(build(inst, "flow", "expected").model)
    assert flow.linear > 0  # the flow balance rows stay linear


def _packing(cost: np.ndarray) -> LinearModel:
    """Pick at most two of the columns; the best two are the optimum."""
    m = LinearModel()
    n = cost.shape[0]
    m.add_columns("x", n, integer=True)
    m.add_rows("two", 1, np.zeros(n, dtype=np.int64), np.arange(n), 1.0,
               -np.inf, 2.0)
    m.cost = cost
    return m


def test_rounded_costs_keep_a_valid_bound():
    # irrational costs: no exact integer multiple, the costs are rounded
    cost = np.sqrt(np.arange(2.0, 9.0)) * np.pi
    assert exact_multiplier(cost) is None
    out = solve_cpsat(_packing(cost), threads=1, gap=0.0)
    best = float(np.sort(cost)[-2:].sum())
    assert out.objective == pytest.approx(best, rel=1e-12)
    assert out.bound >= best
    assert out.bound - best < 1e-5


def test_exact_multiplier_of_reward_times_probability():
    inst, _ = random_instance(30, horizon=1800, seed=0, reward="random")
    w = inst.collect_reward * inst.p
    m = exact_multiplier(w)
    assert m is not None and m <= inst.num_scenarios
    assert np.allclose(w * m, np.round(w * m))


def test_fractional_coefficients_are_refused():
    m = LinearModel()
    m.add_columns("x", 2, integer=True)
    m.add_rows("half", 1, np.zeros(2, dtype=np.int64), np.arange(2), 0.5,
               -np.inf, 1.0)
    m.cost = np.ones(2)
    with pytest.raises(SolverError, match="integral matrix"):
        to_cpsat(m)
    m = LinearModel()
    m.add_columns("z", 1, 0.0, np.inf)
    with pytest.raises(SolverError, match="finite bounds"):
        to_cpsat(m)


def test_hint_is_the_floor_of_a_cut_run():
    inst, _ = random_instance(60, horizon=1800, seed=2, reward="random")
    start = solve(inst, solver="greedy").plan
    res = solve(inst, solver="cpsat", initial_plan=start, time_limit=0.5,
                threads=1)
    w = inst.collect_reward * inst.p
    assert res.objective >= float(w[start.collects].sum()) - 1e-9
    assert is_feasible(res.plan, inst).ok


def test_cut_run_reports_time_limit_and_a_bound_above_the_plan():
    inst, _ = random_instance(60, horizon=1800, seed=0, reward="random")
    b = build(inst, "clique", "expected")
    out = solve_cpsat(b.model, time_limit=1.0, threads=1, gap=0.0)
    assert out.termination is Termination.TIME_LIMIT
    if out.values is not None:
        assert out.bound >= out.objective
        assert is_feasible(b.plan(out.values), inst).ok


def test_gap_stop_is_not_called_optimal():
    cost = np.sqrt(np.arange(2.0, 9.0)) * np.pi
    out = solve_cpsat(_packing(cost), threads=1, gap=0.5)
    if out.bound - out.objective > 1e-6 * out.bound:
        assert out.termination is Termination.GAP
    else:
        assert out.termination is Termination.OPTIMAL


def test_cpsat_solver_matches_milp_and_reports_its_version():
    inst = tiny_instance(8, 3)
    ref = solve(inst, solver="milp", threads=1, gap=0.0)
    res = solve(inst, solver="cpsat", threads=1, gap=0.0)
    assert res.objective == pytest.approx(ref.objective, abs=1e-6)
    assert res.termination is Termination.OPTIMAL
    assert res.details["frontend"] == "cpsat"
    assert res.solver_version.startswith("OR-Tools CP-SAT")


def test_cpsat_solver_refuses_highs_options():
    with pytest.raises(SolverError, match="unknown option 'presolve'"):
        make_params("cpsat", presolve="on")
    assert "method" not in get_solver("cpsat").options


def test_pick_engine_by_size_and_density():
    assert pick_engine("auto", 1000, 100_000) == "cpsat"
    assert pick_engine("auto", 1000, 1_000) == "highs"
    assert pick_engine("auto", 10**6, 10**9) == "highs"
    assert pick_engine("auto", 1000, None) == "highs"
    assert pick_engine("highs", 1000, 100_000) == "highs"
    with pytest.raises(SolverError, match="engine must be"):
        pick_engine("gurobi", 10, 10)


def test_solve_model_dispatches_to_cpsat():
    inst = tiny_instance(6, 2)
    b = build(inst, "clique", "expected")
    ref = solve_highs(b.model, threads=1, gap=0.0)
    out = solve_model("cpsat", b.model, HighsSettings(gap=0.0, threads=1),
                      30.0)
    assert out.objective == pytest.approx(ref.objective, abs=1e-6)
    assert "cpsat_status" in out.details


@pytest.mark.parametrize("engine", ["highs", "cpsat"])
def test_component_engine(monkeypatch, engine):
    # three conflict components, one of them needing a MILP (column
    # generation would prove the day before it)
    from tasking_opt.solvers.milp.methods import direct

    monkeypatch.setattr(direct, "COLGEN_MAX_COLLECTS", 0)
    inst, _ = random_instance(40, horizon=7200, seed=4)
    res = solve(inst, solver="milp", engine=engine, threads=1, gap=0.0,
                method="direct", warm_start=False)
    ref = solve(inst, solver="milp", threads=1, gap=0.0, method="direct",
                engine="highs", components=False)
    assert res.objective == pytest.approx(ref.objective, abs=1e-6)
    assert res.termination is Termination.OPTIMAL
    runs = res.details["component_runs"]
    assert runs and all(r["engine"] == engine for r in runs)


def test_day_windows_with_cpsat():
    inst = tiny_instance(8, 1)
    day = Day(inst, "expected", "clique", HighsSettings(threads=1),
              engine="cpsat")
    idx = np.arange(inst.num_collects)
    got = day.solve_sub(idx, np.zeros(0, dtype=np.int64), 10.0)
    ref = solve(inst, solver="milp", threads=1, gap=0.0)
    assert is_feasible(Plan.from_indices(got, inst.collects.start), inst).ok
    assert float(day.w[got].sum()) == pytest.approx(ref.objective, abs=1e-6)


def test_unknown_engine_is_one_clear_error():
    with pytest.raises(SolverError, match="engine"):
        make_params("milp", engine="gurobi")


@pytest.mark.slow  # about 35 s: a fresh process waits for CP-SAT's search
def test_ctrl_c_stops_a_cpsat_solve(tmp_path):
    """Ctrl-C during a CP-SAT search without a time limit: the command
    stops within seconds with the usual message, writes no plan, and no
    search thread aborts the process at exit."""
    import signal
    import subprocess
    import sys
    import threading
    import time

    from tasking_opt import io

    inst, _ = random_instance(60, horizon=1800, seed=0, reward="random")
    day = io.write(inst, tmp_path / "dense.npz")
    out = tmp_path / "dense.plan.json"
    proc = subprocess.Popen(
        [sys.executable, "-m", "tasking_opt", "solve", str(day),
         "--solver", "cpsat", "-O", "warm_start=false", "--verbose-solver",
         "--time-limit", "300", "-o", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        # a shell's background job starts with SIGINT ignored, and the
        # command would inherit that
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # a thread drains stdout: CP-SAT's log would fill the pipe and block
    seen: list[bytes] = []
    reader = threading.Thread(
        target=lambda: seen.extend(iter(proc.stdout.readline, b"")),
        daemon=True)
    reader.start()
    try:
        # CP-SAT's log says when its search has started
        end = time.monotonic() + 120
        while (b"Starting search" not in b"".join(seen)
               and time.monotonic() < end and proc.poll() is None):
            time.sleep(0.1)
        assert b"Starting search" in b"".join(seen), proc.poll()
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        t0 = time.monotonic()
        proc.wait(timeout=60)
        took = time.monotonic() - t0
        err = proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert took < 10.0, f"took {took:.1f} s to stop"  # loose: shared machine
    assert proc.returncode == 130, err.decode()
    assert b"interrupted" in err
    assert b"terminate called" not in err
    assert not out.exists()
