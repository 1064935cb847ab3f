"""The highspy front end: pass the sparse matrix to HiGHS in one call.

Pyomo builds one Python object per variable and per constraint term, which
is fine for a few thousand collects and far too slow for 10^5-10^6 columns;
this path hands HiGHS the CSC arrays directly, so model build time is numpy
time. It also writes the model as ``.lp``/``.mps`` for other solvers.

HiGHS checks its own ``time_limit`` between phases and inside presolve
(a root cut round can still run past it); its interrupt callbacks fire
inside the simplex, IPM and MIP loops, so a wall-clock guard
(:func:`guard_clock`) stops it there. Loading a model and setting up the
MIP (its clique table: about 5 s for 17 million nonzeros with presolve
off) call no callback, so a run with a finite limit goes on a worker
thread (:func:`run_by`): the caller gets its answer at the deadline,
keeping its own plan, and the run is told to stop, which HiGHS honours at
its first callback. Runs still going at interpreter exit are stopped and
joined (:func:`stop_runs`).
"""

from __future__ import annotations

import atexit
import math
import os
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from ....exceptions import SolverError
from ...base import SolutionStatus, Termination, run_on_own_thread
from ..formulations.model import LinearModel

T = TypeVar("T")

__all__ = [
    "EXIT_S", "FEASIBILITY_JUMP_S_PER_NONZERO", "PRESOLVE_MAX_NONZEROS",
    "PRESOLVE_MAX_NONZEROS_PER_COLUMN", "Abandoned", "HighsOutcome",
    "guard_clock", "highs_version", "load_model", "new_highs", "run_by",
    "running_runs", "solve_highs", "solve_status", "stop_runs",
    "stop_when_reached",
    "valid_bound", "write_model",
]

#: ``presolve="auto"`` switches HiGHS's presolve off above this many
#: nonzeros: on big models it takes minutes and finds little ...
PRESOLVE_MAX_NONZEROS = 2_000_000
#: ... and above this many nonzeros per column, whatever the size: on
#: dense models presolve's clique merging does not stop at the time limit.
PRESOLVE_MAX_NONZEROS_PER_COLUMN = 50
#: Feasibility jump, which does not watch the clock, runs only when the
#: time limit gives it this many seconds per nonzero.
FEASIBILITY_JUMP_S_PER_NONZERO = 1e-5
#: Seconds HiGHS takes to return after an interrupt (freeing a big model):
#: its limit and the clock guard fire this much before the deadline (at
#: most 5 % of the limit).
EXIT_S = 1.0
#: Seconds past its deadline a guarded run may take to hand back its
#: answer before the caller stops waiting for it.
WAIT_S = 0.5


@dataclass
class HighsOutcome:
    """What one HiGHS run returned, in our terms."""

    termination: Termination
    status: SolutionStatus
    values: NDArray[np.float64] | None
    objective: float | None
    bound: float | None
    runtime: float
    details: dict[str, Any] = field(default_factory=dict)


def highs_version() -> str:
    """``"HiGHS x.y.z"`` of the installed highspy."""
    h = new_highs()
    return (
        f"HiGHS {h.versionMajor()}.{h.versionMinor()}.{h.versionPatch()}"
    )


_BANNER_SHOWN = False
_BANNER_LOCK = threading.Lock()


def new_highs() -> Any:
    """A ``highspy.Highs`` without the copyright banner on stdout.

    HiGHS prints it from C on the first construction in a process, before
    ``output_flag`` can be set, so stdout is pointed at /dev/null at the
    file-descriptor level for that one call. A lock holds other threads
    (components solved side by side) until it is done.
    """
    import highspy

    global _BANNER_SHOWN
    if _BANNER_SHOWN:
        return highspy.Highs()
    with _BANNER_LOCK:
        if _BANNER_SHOWN:
            return highspy.Highs()
        sys.stdout.flush()
        saved = os.dup(1)
        try:
            with open(os.devnull, "w") as null:
                os.dup2(null.fileno(), 1)
                h = highspy.Highs()
        finally:
            os.dup2(saved, 1)
            os.close(saved)
        _BANNER_SHOWN = True
    return h


def load_model(model: LinearModel, relax: bool = False) -> Any:
    """A quiet ``highspy.Highs`` holding ``model`` (its LP relaxation if
    ``relax``), maximising."""
    import highspy

    h = new_highs()
    h.setOptionValue("output_flag", False)
    a = model.matrix().tocsc()
    integ = model.integrality
    h.passModel(
        model.num_cols, model.num_rows, int(a.nnz),
        int(highspy.MatrixFormat.kColwise),
        int(highspy.ObjSense.kMaximize), float(model.offset),
        model.objective(), model.col_lower, model.col_upper,
        model.row_lower, model.row_upper,
        a.indptr.astype(np.int32), a.indices.astype(np.int32),
        a.data.astype(np.float64),
        (np.zeros(model.num_cols) if relax else integ).astype(np.int32),
    )
    return h


def write_model(model: LinearModel, path: str | Path) -> Path:
    """Write ``model`` as ``.lp`` or ``.mps`` (by suffix) via HiGHS.

    Raises
    ------
    SolverError
        Unknown suffix or a write failure.
    """
    import highspy

    path = Path(path)
    if path.suffix.lower() not in (".lp", ".mps"):
        raise SolverError(
            f"export path must end in .lp or .mps, got {str(path)!r}"
        )
    h = load_model(model)
    # names make the file readable: x_12, enter_window_40, one_per_target_3
    for blk in model.columns:
        for i in range(blk.size):
            h.passColName(blk.offset + i, f"{blk.name}_{i}")
    for rb in model.rows:
        for i in range(rb.size):
            h.passRowName(rb.offset + i, f"{rb.name}_{i}")
    ok = (highspy.HighsStatus.kOk, highspy.HighsStatus.kWarning)
    if h.writeModel(str(path)) not in ok:
        raise SolverError(f"HiGHS could not write {str(path)!r}")
    return path


def guard_clock(h: Any, deadline: float,
                stop: threading.Event | None = None) -> None:
    """Interrupt ``h`` from its simplex/IPM/MIP loops after ``deadline``
    or once ``stop`` is set.

    ``deadline`` is a :func:`time.monotonic` value. The check is one clock
    read per callback; HiGHS ends with ``kInterrupt`` and keeps its
    incumbent and dual bound.
    """
    def check(event: Any) -> None:
        if time.monotonic() > deadline or (stop is not None
                                           and stop.is_set()):
            event.interrupt()

    h.cbSimplexInterrupt += check
    h.cbIpmInterrupt += check
    h.cbMipInterrupt += check


def stop_when_reached(h: Any, value: float) -> None:
    """Interrupt ``h``'s MIP once its incumbent (a maximisation's primal
    bound) is worth at least ``value``."""
    def check(event: Any) -> None:
        if event.data_out.mip_primal_bound >= value:
            event.interrupt()

    h.cbMipInterrupt += check


class Abandoned(BaseException):
    """Raised inside a worker thread whose caller stopped waiting for it:
    Python work there (cvxpy's or Pyomo's model build) ends at its next
    bytecode instead of running on and keeping a core busy."""


#: Worker threads still running, each with the callable that stops it:
#: stopped and joined at interpreter exit (a HiGHS or CP-SAT thread still
#: inside the engine when the C++ runtime is torn down aborts the process
#: with "terminate called without an active exception").
_RUNS: dict[threading.Thread, Callable[[], None]] = {}
_RUNS_LOCK = threading.Lock()
#: Seconds the exit hook waits for each stopped run to end.
EXIT_WAIT_S = 30.0


def _raise_in(thread: threading.Thread) -> None:
    """Raise :class:`Abandoned` in ``thread`` at its next Python bytecode
    (a thread inside C code sees it when the call returns)."""
    import ctypes

    if thread.ident is not None and thread.is_alive():
        ctypes.pythonapi.PyThreadState_SetAsyncExc(
            ctypes.c_ulong(thread.ident), ctypes.py_object(Abandoned))


def stop_runs(wait: float = EXIT_WAIT_S) -> int:
    """Stop every worker thread still running and wait up to ``wait`` s
    for each to end; the number still alive after that.

    Runs at interpreter exit; a long-lived process (a notebook, a pool
    worker) may call it too.
    """
    with _RUNS_LOCK:
        runs = list(_RUNS.items())
    for thread, stop in runs:
        stop()
    for thread, _ in runs:
        thread.join(wait)
    return sum(t.is_alive() for t, _ in runs)


atexit.register(stop_runs)


def running_runs() -> int:
    """How many worker threads of :func:`run_by` are still running."""
    with _RUNS_LOCK:
        return sum(t.is_alive() for t in _RUNS)


def run_by(work: Callable[[], T], deadline: float,
           stop: Callable[[], None] | None = None,
           ) -> tuple[bool, T | None]:
    """Run ``work`` on a daemon thread until ``deadline`` (monotonic s)
    plus :data:`WAIT_S`; ``(finished, its value)``.

    For calls that cannot be interrupted from outside (HiGHS's set-up of a
    big model, cvxpy's and Pyomo's model builds): past the deadline the
    caller goes on without the answer, and the run is stopped: ``stop``
    (a HiGHS run: the flag its interrupt callbacks read) is called and
    :class:`Abandoned` is raised in the thread, which ends Python work at
    once and C work when it returns. An exception in ``work`` is raised
    here.
    """
    box: dict[str, Any] = {}

    def target() -> None:
        try:
            box["value"] = work()
        except BaseException as e:  # re-raised in the caller's thread
            box["error"] = e
        finally:
            with _RUNS_LOCK:
                _RUNS.pop(threading.current_thread(), None)

    t = threading.Thread(target=target, daemon=True, name="tasking-opt-run")

    def halt() -> None:
        if stop is not None:
            stop()
        _raise_in(t)

    with _RUNS_LOCK:
        _RUNS[t] = halt
    t.start()
    t.join(max(deadline + WAIT_S - time.monotonic(), 0.0))
    if t.is_alive():
        halt()
        return False, None
    if "error" in box:
        raise box["error"]
    return True, box["value"]


def valid_bound(termination: Termination, bound: float | None,
                objective: float | None) -> float | None:
    """``bound`` where it can be trusted as an upper bound, else None.

    A run that ended in an unknown state or an error reports no bound
    (HiGHS then can hand back a dual bound of 0), and a bound below the
    objective of the plan it came with is no bound of a maximisation.

    Examples
    --------
    >>> valid_bound(Termination.TIME_LIMIT, 12.0, 10.0)
    12.0
    >>> valid_bound(Termination.UNKNOWN, 0.0, None) is None
    True
    >>> valid_bound(Termination.TIME_LIMIT, 9.0, 10.0) is None
    True
    >>> valid_bound(Termination.OPTIMAL, 9.0, 10.0)
    10.0
    """
    if termination in (Termination.UNKNOWN, Termination.ERROR):
        return None
    if bound is None or not math.isfinite(bound):
        return None
    if objective is not None and (
            bound < objective - 1e-6 * max(1.0, abs(objective))):
        # a proven optimum is its own bound
        return (float(objective) if termination == Termination.OPTIMAL
                else None)
    return float(bound)


def _mip_settings(h: Any, model: LinearModel, time_limit: float,
                  presolve: str) -> str:
    """MIP-only settings; returns the presolve used (``"on"``/``"off"``)."""
    # symmetry detection took much of the time on dense models and its
    # orbitopes did not shorten the solve
    h.setOptionValue("mip_detect_symmetry", False)
    nnz = model.matrix().nnz
    used = "on"
    if presolve == "noprobe":
        # presolve without its probing, which on the long chains of the
        # onboard storage rows runs to the time limit and finds little
        h.setOptionValue("presolve_rule_off", 32768)
    if presolve == "off" or (
        presolve == "auto" and (
            nnz > PRESOLVE_MAX_NONZEROS
            or nnz > PRESOLVE_MAX_NONZEROS_PER_COLUMN * model.num_cols)
    ):
        h.setOptionValue("presolve", "off")
        # the root reduced-cost heuristic solves a sub-MIP whose presolve
        # calls no interrupt callback
        h.setOptionValue("mip_heuristic_run_root_reduced_cost", False)
        used = "off"
    if math.isfinite(time_limit) and (
        time_limit < FEASIBILITY_JUMP_S_PER_NONZERO * nnz
    ):
        # feasibility jump does not watch the clock: run it only when it
        # can finish inside the limit
        h.setOptionValue("mip_heuristic_run_feasibility_jump", False)
    return used


def _set_start(h: Any, warm_start: NDArray[np.float64]) -> None:
    import highspy

    sol = highspy.HighsSolution()
    sol.col_value = np.asarray(warm_start, dtype=np.float64)
    sol.value_valid = True
    h.setSolution(sol)


def _set_clock(h: Any, deadline: float, time_limit: float,
               stop: threading.Event | None = None) -> None:
    """HiGHS's limit and the guard, both :data:`EXIT_S` before the
    deadline (at most 5 % of the limit); the guard also fires once
    ``stop`` is set."""
    end = deadline - min(EXIT_S, 0.05 * time_limit)
    left = max(end - time.monotonic(), 0.01)
    h.setOptionValue("time_limit", left)
    guard_clock(h, time.monotonic() + left, stop)


def solve_status(
    model_status: Any, has_solution: bool, relax: bool, gap: float,
    mip_gap: float, objective: float | None, bound: float | None,
) -> tuple[Termination, SolutionStatus]:
    """HiGHS's model status in our terms.

    HiGHS reports Optimal once the gap is within ``mip_rel_gap``: that is
    :attr:`Termination.OPTIMAL` only when the gap is closed (or none was
    allowed), else :attr:`Termination.GAP`.

    Examples
    --------
    >>> import highspy
    >>> K = highspy.HighsModelStatus
    >>> [s.value for s in solve_status(K.kOptimal, True, False, 1e-4,
    ...                                 1e-5, 9.9, 10.0)]
    ['gap', 'feasible']
    >>> [s.value for s in solve_status(K.kInterrupt, False, False, 1e-4,
    ...                                 1.0, None, None)]
    ['time_limit', 'none']
    """
    import highspy

    K = highspy.HighsModelStatus
    if model_status == K.kOptimal:
        rel = float(mip_gap) if not relax else 0.0
        closed = bound is not None and objective is not None and (
            bound - objective <= 1e-6 * max(1.0, abs(bound)))
        term = (Termination.OPTIMAL if rel <= 1e-9 or gap <= 1e-9 or closed
                else Termination.GAP)
    elif model_status in (K.kTimeLimit, K.kInterrupt):
        term = Termination.TIME_LIMIT
    elif model_status in (K.kIterationLimit, K.kSolutionLimit):
        term = Termination.ITERATION_LIMIT
    elif model_status in (K.kInfeasible, K.kUnboundedOrInfeasible):
        term = Termination.INFEASIBLE
    else:
        term = Termination.UNKNOWN
    if not has_solution:
        status = SolutionStatus.NONE
    elif term == Termination.OPTIMAL:
        status = SolutionStatus.OPTIMAL
    else:
        status = SolutionStatus.FEASIBLE
    return term, status


def _set_options(h: Any, gap: float, seed: int, threads: int | None,
                 relax: bool, lp_solver: str | None) -> None:
    """Gap, seed, threads and, for a relaxation, the LP algorithm."""
    h.setOptionValue("mip_rel_gap", float(gap))
    h.setOptionValue("random_seed", int(seed))
    if threads is not None:
        h.setOptionValue("threads", int(threads))
    if relax and lp_solver is not None:
        h.setOptionValue("solver", lp_solver)
        if lp_solver == "ipm":
            h.setOptionValue("run_crossover", "off")


def _solution(h: Any) -> tuple[Any, Any, NDArray[np.float64] | None,
                               float | None]:
    """Model status, info, column values and objective of a finished run
    (values and objective None without a feasible solution)."""
    ms = h.getModelStatus()
    info = h.getInfo()
    has = int(info.primal_solution_status) == 2  # kSolutionStatusFeasible
    values = np.asarray(h.getSolution().col_value) if has else None
    obj = float(info.objective_function_value) if has else None
    return ms, info, values, obj


def solve_highs(
    model: LinearModel,
    *,
    time_limit: float = math.inf,
    gap: float = 1e-4,
    threads: int | None = None,
    seed: int = 0,
    verbose: bool = False,
    warm_start: NDArray[np.float64] | None = None,
    relax: bool = False,
    lp_solver: str | None = None,
    presolve: str = "auto",
    stop_at: float | None = None,
) -> HighsOutcome:
    """Solve ``model`` (maximise) with HiGHS.

    Parameters
    ----------
    model
        The model.
    time_limit, gap, threads, seed, verbose
        Passed to HiGHS (``gap`` is ``mip_rel_gap``).
    warm_start
        A full feasible column vector, handed to HiGHS as its first
        incumbent.
    relax
        Solve the LP relaxation instead.
    lp_solver
        HiGHS ``solver`` for the relaxation: ``"ipm"`` runs the interior
        point method without crossover (much faster than dual simplex on
        the flow model; the value is then optimal to IPM tolerance).
    presolve
        ``"on"``, ``"off"`` or ``"auto"``: off for MILPs with more than
        :data:`PRESOLVE_MAX_NONZEROS` nonzeros or more than
        :data:`PRESOLVE_MAX_NONZEROS_PER_COLUMN` per column, where HiGHS's
        presolve (probing, clique merging) takes minutes and finds little.
    stop_at
        Interrupt the MIP once its incumbent is worth at least this (a
        bound known from elsewhere, less its tolerance: such a plan is
        proven, and the search could only close HiGHS's own gap).

    Returns
    -------
    HighsOutcome
        Status mapped to :class:`Termination` / :class:`SolutionStatus`; the
        bound is HiGHS's dual bound (the LP value when ``relax``).
    """
    # the limit counts from here: passing a big model to HiGHS takes
    # seconds that HiGHS's own clock does not see
    deadline = time.monotonic() + time_limit

    def prepared() -> tuple[Any, str | None]:
        h = load_model(model, relax=relax)
        h.setOptionValue("output_flag", bool(verbose))
        used = (None if relax
                else _mip_settings(h, model, time_limit, presolve))
        _set_options(h, gap, seed, threads, relax, lp_solver)
        if warm_start is not None and not relax:
            _set_start(h, warm_start)
        if stop_at is not None and not relax:
            stop_when_reached(h, stop_at)
        return h, used

    if math.isfinite(time_limit):
        got = _run_until(prepared, deadline, time_limit)
        if got is None:
            return _abandoned(model, time_limit)
        h, presolve_used = got
    else:
        h, presolve_used = prepared()
        run_on_own_thread(h)
    ms, info, values, obj = _solution(h)
    if warm_start is not None and not relax and _disagree(model, values,
                                                          obj):
        # HiGHS can improve a MIP start inside presolve and report the
        # better objective while handing back the start vector: solve
        # again without the start so that value and vector agree (with no
        # time left for that, the vector's own value stands)
        if deadline - time.monotonic() < 0.5:
            obj = float(model.objective() @ values) + model.offset
            return _outcome(h, model, ms, info, values, obj, relax, gap,
                            presolve_used)
        return solve_highs(
            model, time_limit=max(deadline - time.monotonic(), 0.5),
            gap=gap, threads=threads, seed=seed, verbose=verbose,
            warm_start=None, relax=relax, lp_solver=lp_solver,
            presolve=presolve, stop_at=stop_at,
        )
    return _outcome(h, model, ms, info, values, obj, relax, gap,
                    presolve_used)


def _run_until(prepared: Callable[[], tuple[Any, str | None]],
               deadline: float, time_limit: float,
               ) -> tuple[Any, str | None] | None:
    """Load (``prepared``) and run on a worker until ``deadline``: the
    Highs object and the presolve used, or None where the run was given
    up (and told to stop). The load runs there too: it cannot be
    interrupted, and the caller is not held by it past the deadline."""
    stop = threading.Event()

    def work() -> tuple[Any, str | None]:
        h, used = prepared()
        _set_clock(h, deadline, time_limit, stop)
        h.run()
        return h, used

    finished, got = run_by(work, deadline, stop.set)
    return got if finished else None


def _abandoned(model: LinearModel, time_limit: float) -> HighsOutcome:
    """A run still loading or in a phase without callbacks (its set-up)
    at its deadline, and stopped: no solution, no bound."""
    return HighsOutcome(
        Termination.TIME_LIMIT, SolutionStatus.NONE, None, None, None,
        float(time_limit),
        {"highs_status": "Abandoned at the deadline (loading or setting up "
                         "the model)",
         "rows": model.num_rows, "cols": model.num_cols,
         "nonzeros": int(model.matrix().nnz)})


def _disagree(model: LinearModel, values: NDArray[np.float64] | None,
              obj: float | None) -> bool:
    """The reported objective is not the returned vector's value."""
    if values is None or obj is None:
        return False
    val = float(model.objective() @ values) + model.offset
    return abs(val - obj) > 1e-6 * max(1.0, abs(obj))


def _outcome(
    h: Any, model: LinearModel, ms: Any, info: Any,
    values: NDArray[np.float64] | None, obj: float | None, relax: bool,
    gap: float, presolve_used: str | None,
) -> HighsOutcome:
    """What a finished run returned: status, bound and details."""
    import highspy

    if relax:
        bound = obj if ms == highspy.HighsModelStatus.kOptimal else None
    else:
        bound = float(info.mip_dual_bound)
        if not math.isfinite(bound):
            bound = None
    term, status = solve_status(ms, values is not None, relax, gap,
                                info.mip_gap, obj, bound)
    bound = valid_bound(term, bound, obj)
    details: dict[str, Any] = {
        "highs_status": h.modelStatusToString(ms),
        "rows": model.num_rows, "cols": model.num_cols,
        "nonzeros": int(model.matrix().nnz),
        "simplex_iterations": int(info.simplex_iteration_count),
    }
    if not relax:
        details["presolve"] = presolve_used
        details["root_reduced_cost_heuristic"] = presolve_used
        details["nodes"] = int(info.mip_node_count)
        details["mip_gap"] = float(info.mip_gap)
    return HighsOutcome(
        term, status, values, obj, bound, float(h.getRunTime()), details
    )
