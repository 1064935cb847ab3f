"""ng-chain values through each collect: bounds on the plans using it."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.fleet import combine
from tasking_opt.engine.synthetic import chain_instance, random_instance
from tasking_opt.solvers.paths.ngchains import NgChains
from tasking_opt.solvers.paths.ngvalues import NgPathValues

from .oracles import best_plan_value


def best_through(inst, w: np.ndarray, c: int) -> float:
    """Best feasible plan that takes collect ``c`` (brute force: a weight
    high enough that every best plan takes it)."""
    big = 1e3 + np.abs(w).sum()
    boosted = w.copy()
    boosted[c] += big
    return best_plan_value(inst, boosted) - big


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("labels, memory", [(2, 1), (8, 8)])
def test_each_collects_bound_holds_every_plan_through_it(
        seed: int, labels: int, memory: int) -> None:
    """For weights of any sign, ``f(a) + g(a) - w_a`` is at least the best
    feasible plan through ``a``, and the forward best at least the best
    plan, for the smallest label and memory sizes too."""
    inst = random_instance(6, horizon=1800.0, seed=seed,
                           windows_per_target=2.0,
                           window_duration=(40.0, 90.0))[0]
    pv = NgPathValues.of_instance(inst, labels=labels, memory=memory)
    assert pv is not None
    rng = np.random.default_rng(seed)
    for _ in range(3):
        w = rng.uniform(-1.0, 1.0, inst.num_collects)
        f, g, best = pv.values(w)
        assert best >= best_plan_value(inst, w) - 1e-9
        through = f + g - w
        for c in range(inst.num_collects):
            assert through[c] >= best_through(inst, w, c) - 1e-9


def test_the_two_directions_agree_on_a_chain() -> None:
    """On a day that is one chain, each collect's ending and starting
    values are its prefix and suffix sums, and the backward best is the
    forward one."""
    inst = chain_instance(5)
    w = np.arange(1.0, 6.0)
    f, g, best = NgPathValues.of_instance(inst).values(w)
    assert f.tolist() == np.cumsum(w).tolist()
    assert g.tolist() == np.cumsum(w[::-1])[::-1].tolist()
    assert best == f.max() == 15.0


@pytest.mark.parametrize("seed", range(4))
def test_upper_bounds_hold_every_plan_for_any_multipliers(seed: int) -> None:
    """``UB(a)`` bounds every plan through ``a`` for multipliers >= 0, and
    ``L`` is the ng chain's Lagrangian bound, above the best plan."""
    inst = random_instance(6, horizon=1800.0, seed=seed,
                           windows_per_target=2.0,
                           window_duration=(40.0, 90.0))[0]
    pv = NgPathValues.of_instance(inst)
    tgt = inst.collects.target.astype(np.int64)
    rng = np.random.default_rng(seed)
    w = rng.uniform(0.0, 1.0, inst.num_collects)
    lam = rng.uniform(0.0, 0.8, inst.num_targets)
    ub, bound = pv.upper_bounds(w, tgt, lam)
    value, _ = NgChains.of_instance(inst).best_path(w - lam[tgt])
    assert bound == pytest.approx(lam.sum() + value)
    assert bound >= best_plan_value(inst, w) - 1e-9
    assert ub.max() <= bound + 1e-9
    for c in range(inst.num_collects):
        assert ub[c] >= best_through(inst, w, c) - 1e-9


def test_a_fleet_has_no_reversed_day() -> None:
    inst = random_instance(4, horizon=1200.0, seed=0)[0]
    assert NgPathValues.of_instance(combine([inst, inst], ["a", "b"])) is None
