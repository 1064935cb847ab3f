"""Monte Carlo tree search on the tasking MDP."""

from __future__ import annotations

import pytest

from tasking_opt.evaluate import is_feasible
from tasking_opt.instance import Instance
from tasking_opt.solvers import solve


def test_mcts_same_seed_same_plan(small: Instance) -> None:
    a = solve(small, "mcts", seed=7, iterations=16)
    b = solve(small, "mcts", seed=7, iterations=16)
    assert a.plan.collects.tolist() == b.plan.collects.tolist()
    assert is_feasible(a.plan, small)


@pytest.mark.parametrize("rollout", ["greedy", "random"])
def test_mcts_plans_are_feasible(small: Instance, rollout: str) -> None:
    res = solve(small, "mcts", seed=1, iterations=8, rollout=rollout,
                semi_markov=True, discount=0.995)
    assert is_feasible(res.plan, small)
    assert res.score.expected > 0
