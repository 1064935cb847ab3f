"""Longest chains with ng-memory: bounds and the returns they forbid."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.solvers.paths.chains import longest_chain_no_return
from tasking_opt.solvers.paths.ngchains import NgChains
from tasking_opt.solvers.paths.values import PathValues

from .oracles import best_plan_value


def window_returns(inst, path: np.ndarray) -> int:
    """Collects of ``path`` in a window the path has already been in."""
    win = inst.collects.window[path]
    return int(path.size - np.unique(win).size)


@pytest.mark.parametrize("seed", range(10))
@pytest.mark.parametrize("labels, memory", [(2, 1), (3, 2), (8, 8)])
def test_ng_chain_bounds_every_plan(seed: int, labels: int,
                                    memory: int) -> None:
    """For any weights (any sign) and any label and memory sizes, even the
    smallest (catch-alls everywhere), the ng chain is worth at least every
    feasible plan; its path is a chain worth exactly its value."""
    inst = random_instance(6, horizon=1800.0, seed=seed,
                           windows_per_target=2.0,
                           window_duration=(40.0, 90.0))[0]
    ng = NgChains.of_instance(inst, labels=labels, memory=memory)
    rng = np.random.default_rng(seed)
    for _ in range(6):
        w = rng.uniform(-1.0, 1.0, inst.num_collects)
        value, path = ng.best_path(w)
        assert value >= best_plan_value(inst, w) - 1e-9
        assert float(w[path].sum()) == pytest.approx(value, abs=1e-9)
        if path.size > 1:
            assert inst.may_follow(path[:-1], path[1:]).all()


@pytest.mark.parametrize("seed", range(6))
def test_enough_labels_forbid_every_return_into_a_window(seed: int) -> None:
    """With labels and memory to spare no chain re-enters a window (X, Y,
    Z, X included), so the value is at most the no-return chain's; on these
    long-window days some weights make it strictly lower."""
    inst = random_instance(5, horizon=1200.0, seed=seed,
                           window_duration=(150.0, 200.0),
                           collect_step=5.0)[0]
    pv = PathValues(inst)
    ng = NgChains(pv.chains, inst.collects.start, inst.collects.target,
                  labels=64, memory=32)
    rng = np.random.default_rng(seed)
    strict = 0
    for _ in range(10):
        w = rng.uniform(0.0, 1.0, inst.num_collects)
        value, path = ng.best_path(w)
        nr, _ = longest_chain_no_return(pv.chains, w)
        assert window_returns(inst, path) == 0
        assert value <= nr + 1e-9
        strict += value < nr - 1e-9
    assert strict > 0


def test_sizes_are_checked() -> None:
    inst = random_instance(3, horizon=600.0, seed=0)[0]
    with pytest.raises(ValueError, match="labels >= 2"):
        NgChains.of_instance(inst, labels=1)
    with pytest.raises(ValueError, match="memory >= 1"):
        NgChains.of_instance(inst, memory=0)


def test_empty_day() -> None:
    inst = random_instance(3, horizon=600.0, seed=0)[0]
    ng = NgChains.of_instance(inst)
    value, path = ng.best_path(np.full(inst.num_collects, -1.0))
    assert value == 0.0 and path.size == 0
