"""Crowded synthetic days for the local search tests."""

from __future__ import annotations

from tasking_opt.engine.synthetic import random_instance


def dense_day(seed: int, rate: float = 1.0):
    # a crowded 2-hour day: the greedy plans leave targets short
    inst, _ = random_instance(150, horizon=2 * 3600.0, seed=seed,
                              slew_rate=rate)
    return inst
