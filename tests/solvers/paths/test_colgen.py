"""Column generation on the Lagrangian dual: exact block cuts, the LP below
every Lagrangian bound, the bound above the brute-force optimum."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.solvers.base import collect_weights, target_best
from tasking_opt.solvers.paths.colgen import column_generation, exact_blocks
from tasking_opt.solvers.paths.lagrangian import subgradient
from tasking_opt.solvers.paths.ngchains import NgChains
from tasking_opt.solvers.paths.values import PathValues

from .oracles import brute_force, repeat_instance


def _sparse_day(seed: int):
    # short windows over a long horizon: gaps longer than any slew
    return random_instance(12, horizon=6 * 3600.0, seed=seed,
                           window_duration=(40.0, 90.0), reward="random")[0]


@pytest.mark.parametrize("seed", range(3))
def test_every_collect_of_a_later_block_may_follow_an_earlier_one(seed):
    inst = _sparse_day(seed)
    block = exact_blocks(inst)
    assert block[0] == 0 and np.all(np.diff(block) >= 0)
    assert block.max() >= 1  # the day does split
    n = inst.num_collects
    a, b = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    later = block[b] > block[a]
    assert inst.may_follow(a[later], b[later]).all()
    # and each cut is the first index where that holds
    for i in np.flatnonzero(np.diff(block)) + 1:
        assert inst.may_follow(np.arange(i)[:, None],
                               np.arange(i, n)[None, :]).all()


def _days():
    for seed in range(3):
        yield f"sparse{seed}", _sparse_day(seed)
        yield f"repeat{seed}", repeat_instance(seed)


@pytest.mark.parametrize("name,inst", list(_days()), ids=lambda v: v
                         if isinstance(v, str) else "")
@pytest.mark.parametrize("ng", [False, True])
def test_the_lp_sits_below_every_bound_and_the_bound_above_the_optimum(
        name, inst, ng):
    w = collect_weights(inst, "expected")
    tgt = inst.collects.target.astype(np.int64)
    nt = inst.num_targets
    pv = PathValues(inst)
    price = NgChains.of_instance(inst, pv.chains) if ng else pv
    lam0 = target_best(tgt, w, nt)
    cert = column_generation(price.best_path, w, tgt, nt, exact_blocks(inst),
                             lam0, time_limit=30.0)
    best = brute_force(inst, w)
    assert cert.bound >= best - 1e-9
    assert cert.converged
    assert cert.lp <= cert.bound + 1e-9
    assert cert.lp >= best - 1e-7  # the LP relaxes the plans too
    # lp <= min L: no multipliers give a Lagrangian bound below the LP
    rng = np.random.default_rng(0)
    for lam in [cert.lam, lam0, np.zeros(nt),
                *(cert.lam * rng.uniform(0.5, 1.5, nt) for _ in range(20))]:
        value, _ = price.best_path(w - lam[tgt])
        assert lam.sum() + value >= cert.lp - 1e-7
    # and the subgradient never gets below the converged dual
    sub = subgradient(price, w, tgt, nt, best, iterations=400, lam0=lam0)
    assert sub.bound >= cert.lp - 1e-7


def test_a_warm_start_from_the_subgradient_only_lowers_its_bound():
    inst = random_instance(60, horizon=3 * 3600.0, seed=5,
                           reward="random")[0]
    w = collect_weights(inst, "expected")
    tgt = inst.collects.target.astype(np.int64)
    nt = inst.num_targets
    pv = PathValues(inst)
    seen: list[np.ndarray] = []

    class Recorded:
        def best_path(self, weights):
            value, path = pv.best_path(weights)
            seen.append(np.asarray(path))
            return value, path

    sub = subgradient(Recorded(), w, tgt, nt, 0.0, iterations=30)
    cert = column_generation(pv.best_path, w, tgt, nt, exact_blocks(inst),
                             sub.lam, seen, time_limit=60.0)
    assert cert.bound <= sub.bound + 1e-9
    assert cert.converged and cert.lp == pytest.approx(cert.bound, abs=1e-6)
    assert cert.columns >= 1 and cert.iterations >= 1
