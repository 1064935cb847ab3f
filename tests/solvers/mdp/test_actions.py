"""Action generation of the MDP and its bounded caches."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.instance import Instance
from tasking_opt.solvers import solve
from tasking_opt.solvers.mdp import ActionModel, ForwardSearch
from tasking_opt.solvers.mdp.actions import IndexCache

from .reference import direct_actions


@pytest.mark.parametrize("horizon", [0.0, 45.0, 200.0, 400.0])
def test_candidates_match_the_successor_lists(small: Instance,
                                              horizon: float) -> None:
    am = ActionModel(small, horizon)
    c = small.collects
    for a in range(0, small.num_collects, 7):
        succ = small.successors(a)
        want = succ[c.start[succ] <= c.end[a] + horizon]
        want = want[np.lexsort((want, c.start[want]))]
        np.testing.assert_array_equal(am.candidates(a), want)


def test_root_actions_skip_idle_gaps(small: Instance) -> None:
    am = ActionModel(small, 30.0)
    rng = np.random.default_rng(0)
    for _ in range(30):
        taken = rng.random(small.num_targets) < 0.5
        last = int(rng.integers(-1, small.num_collects))
        np.testing.assert_array_equal(
            am.root_actions(last, taken),
            direct_actions(small, last, taken, 30.0))


def test_bounded_caches_change_no_decision(small: Instance) -> None:
    ref = solve(small, "mdp", depth=3, horizon=90.0).plan.collects.tolist()
    # one bound for both caches (candidates and value order), far below
    # what the day's lists need, so they are cleared again and again
    model = ActionModel(small, 90.0, cache_elements=50)
    fs = ForwardSearch(model, 3, 0.95, False, cache_elements=50)
    assert fs.plan()[0] == ref


def test_a_full_index_cache_starts_over() -> None:
    cache = IndexCache(np.zeros(3), capacity=4)
    cache.put(0, np.arange(3))
    cache.put(1, np.arange(1))
    assert cache.get(0).tolist() == [0, 1, 2]
    cache.put(2, np.arange(2))  # 3 + 1 + 2 > 4: the cache is cleared
    assert cache.get(0) is None and cache.get(1) is None
    assert cache.get(2).tolist() == [0, 1]
