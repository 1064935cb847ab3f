"""Compiled kernels load before a solver's clock starts (issue 29, item 3).

Each check runs in a fresh process: a test process has loaded most
kernels already, which would hide one that a solve loads under its clock.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import tasking_opt
from tasking_opt.engine.synthetic import random_instance
from tasking_opt.io import write

from ..helpers import DATA

ROOT = Path(tasking_opt.__file__).parents[1]

# Solves each (instance, solver, options) of argv[1] (JSON) in this fresh
# process and prints, per solve, the tasking_opt kernels that gained a
# compiled signature during the solver's own run (after solve()'s
# warm-up): loaded or compiled under the clock.
_UNDER_CLOCK = r"""
import gc, json, sys
from numba.core.dispatcher import Dispatcher
from tasking_opt.io import read_instance
from tasking_opt.solvers import _load_compiled, get_solver, make_params

def signatures():
    return {f"{d.py_func.__module__}.{d.py_func.__name__}": len(d.signatures)
            for d in gc.get_objects() if isinstance(d, Dispatcher)
            and d.py_func.__module__.startswith("tasking_opt")}

out = []
for path, name, opts in json.loads(sys.argv[1]):
    inst = read_instance(path)
    impl, params = get_solver(name)(), make_params(name, **opts)
    _load_compiled(inst, impl, params)
    before = signatures()
    impl.solve(inst, params)
    out.append(sorted(k for k, v in signatures().items()
                      if v > before.get(k, 0)))
print(json.dumps(out))
"""


def _env(cache: Path | None = None) -> dict[str, str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), os.environ.get("PYTHONPATH", "")])}
    if cache is not None:
        env["NUMBA_CACHE_DIR"] = str(cache)
    return env


def test_no_kernel_loads_under_the_clock():
    cases = [
        (str(DATA / f"{day}.npz"), solver, {"time_limit": 30.0, **opts})
        for day, solver, opts in (
            ("fleet2_random8", "mdp", {}), ("fleet2_random8", "mcts", {}),
            ("fleet2_random8", "graph", {}), ("onboard_random8", "mdp", {}),
            ("onboard_random8", "mcts", {}),
            ("random8", "mdp", {"max_collects_per_target": 2}))
    ]
    proc = subprocess.run(
        [sys.executable, "-c", _UNDER_CLOCK, json.dumps(cases)],
        capture_output=True, text=True, env=_env(), check=True)
    loaded = json.loads(proc.stdout.strip().splitlines()[-1])
    late = {f"{Path(p).stem} {s} {o}": k
            for (p, s, o), k in zip(cases, loaded) if k}
    assert late == {}


def _solve(day: Path, solver: str, plan: Path, cache: Path) -> str:
    """``tasking-opt solve`` in a fresh process; its summary."""
    proc = subprocess.run(
        [sys.executable, "-m", "tasking_opt", "solve", str(day), "-s",
         solver, "--seed", "3", "--time-limit", "5", "-o", str(plan),
         "--quiet"],
        capture_output=True, text=True, env=_env(cache), check=True)
    return proc.stdout


@pytest.mark.slow
@pytest.mark.parametrize("solver", ["mdp", "mcts"])
def test_same_plan_on_a_cold_and_a_warm_cache(tmp_path, solver):
    # on an empty cache numba compiles the search's kernels (tens of
    # seconds): counted by the clock, they made a 5 s run fall back to
    # depth 1 (mdp) or to the greedy completion (mcts), and another plan
    inst, _ = random_instance(300, horizon=86400.0, seed=0)
    day = tmp_path / "day300.npz"
    write(inst, day)
    cache = tmp_path / "numba-cache"
    cache.mkdir()
    cold = _solve(day, solver, tmp_path / "cold.json", cache)
    assert any(cache.rglob("*.nbi"))  # the first run compiled, and cached
    warm = _solve(day, solver, tmp_path / "warm.json", cache)
    for summary in (cold, warm):
        # not cut by the clock: every step at full depth
        assert "termination           heuristic" in summary
    assert ((tmp_path / "cold.json").read_bytes()
            == (tmp_path / "warm.json").read_bytes())
