"""Monte Carlo tree search on the tasking MDP."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.evaluate import is_feasible
from tasking_opt.instance import Instance
from tasking_opt.solvers import solve
from tasking_opt.solvers.base import Timer
from tasking_opt.solvers.mdp import ActionModel, Mcts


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


def test_mcts_cut_by_its_limit_still_plans_the_whole_day(small: Instance):
    """With --time-limit 1, mcts returned one collect for a whole day: the
    rest of the day is now planned by the greedy rule, and the plan is
    never below the greedy plan."""
    from tasking_opt.solvers.base import collect_weights
    from tasking_opt.solvers.heuristics.greedy import greedy_plan

    res = solve(small, "mcts", time_limit=1e-9)
    w = collect_weights(small, "expected")
    greedy = greedy_plan(small, "probability")
    assert res.termination.value == "time_limit"
    assert res.details["simulations"] == 0
    assert res.objective >= float(w[greedy.collects].sum()) - 1e-9
    assert len(res.plan) > 1
    assert is_feasible(res.plan, small)


def test_mcts_decision_stops_simulating_when_the_clock_expires(
        small: Instance) -> None:
    from tasking_opt.solvers.base import Timer
    from tasking_opt.solvers.mdp import ActionModel, Mcts

    model = ActionModel(small, 120.0)
    mc = Mcts(model, iterations=64, depth=6, exploration=1.0,
              rollout="greedy", discount=0.95, semi_markov=False, seed=0)
    taken = np.zeros(small.num_targets, dtype=bool)
    root = model.root_actions(-1, taken)
    assert root.size > 1
    assert mc.best_action(-1, root, taken, Timer(1e-9)) == -2
    assert mc.simulations == 0
    assert mc.best_action(-1, root, taken, Timer(60.0)) >= 0
    assert mc.simulations == 64


def _mcts(small: Instance, iterations: int = 8) -> Mcts:
    return Mcts(ActionModel(small, 120.0), iterations=iterations, depth=6,
                exploration=1.0, rollout="greedy", discount=0.95,
                semi_markov=False, seed=0)


def test_mcts_keeps_back_the_time_its_completion_needs(
        small: Instance) -> None:
    """A cut run completed its day by greedy after the clock ran out (two
    greedy passes of ~1 s each past a 2-s limit): the search now leaves
    the time the completion of its plan needs."""
    free = _mcts(small).plan(Timer(60.0), reserve=lambda plan: 0.0)
    assert free == _mcts(small).plan()
    assert free[1] and len(free[0]) > 1
    mc = _mcts(small)
    assert mc.plan(Timer(60.0), reserve=lambda plan: 1e9) == ([], False)
    assert mc.simulations == 0
    # an action is decided but not committed where the plan with it would
    # not leave its completion's time
    mc = _mcts(small)
    late = mc.plan(Timer(60.0),
                   reserve=lambda plan: 1e9 if len(plan) > 2 else 0.0)
    assert late == (free[0][:2], False)
    assert mc.simulations > 0


def test_greedy_floor_completes_a_plan_once(small: Instance) -> None:
    from tasking_opt.solvers.heuristics.greedy import greedy_completion
    from tasking_opt.solvers.mdp import RESERVE_MARGIN, GreedyFloor

    model = ActionModel(small, 120.0)
    floor = GreedyFloor(small, model)
    greedy = greedy_completion(small, []).collects.tolist()
    assert floor.collects.tolist() == greedy
    # the greedy plan's start completes to the greedy plan, at no cost
    assert floor.complete(greedy[:5]) == greedy
    assert floor.completion_s(greedy[:5]) == 0.0
    other = [c for c in greedy_completion(small, [greedy[1]]).collects
             .tolist()][:3]
    assert other[:1] != greedy[:1]
    assert floor.complete(other) == greedy_completion(
        small, other).collects.tolist()
    # elsewhere the timed pass, scaled by the share of the day left
    early, late = floor.completion_s(other[:1]), floor.completion_s(other)
    assert 0.0 < late <= early <= RESERVE_MARGIN * floor.seconds
