"""Test helpers: cached reading of files in tests/data, and the tiny
synthetic days the exact solvers are checked on by brute force."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from tasking_opt import io
from tasking_opt.engine.synthetic import chain_instance, random_instance

DATA = Path(__file__).parent / "data"


@lru_cache
def read(name: str):
    """Read tests/data/<name> (cached: instances are immutable)."""
    return io.read(DATA / name)


def tiny_instance(k: int, seed: int):
    """A ``k``-target, 15-minute synthetic day small enough for brute force."""
    inst, _ = random_instance(
        k, horizon=900, seed=seed, window_duration=(30, 80),
        timing_sigma=(5, 30), collect_step=15.0,
    )
    return inst


#: name -> maker of the tiny instances the exact-solver tests run on
TINY = {
    "chain5": lambda: chain_instance(5, p=0.7),
    "rand4s0": lambda: tiny_instance(4, 0),
    "rand5s1": lambda: tiny_instance(5, 1),
    "rand6s2": lambda: tiny_instance(6, 2),
    "rand8s0": lambda: tiny_instance(8, 0),
}
