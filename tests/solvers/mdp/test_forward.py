"""Forward search on the tasking MDP."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.synthetic import chain_instance
from tasking_opt.evaluate import is_feasible
from tasking_opt.instance import Instance
from tasking_opt.solvers import solve
from tasking_opt.solvers.heuristics.greedy import at_least_greedy
from tasking_opt.solvers.mdp import ActionModel, ForwardSearch

from .reference import greedy_rule, q_value


@pytest.mark.parametrize("horizon", [30.0, 120.0, 600.0])
def test_depth_one_is_the_greedy_rule(small: Instance,
                                      horizon: float) -> None:
    res = solve(small, "mdp", depth=1, horizon=horizon)
    assert res.plan.collects.tolist() == greedy_rule(small, horizon)


@pytest.mark.parametrize("case", ["tiny", "revisits"])
@pytest.mark.parametrize("depth", [2, 3, 4])
@pytest.mark.parametrize("semi", [False, True])
def test_vectorised_search_equals_the_recursion(
        request: pytest.FixtureRequest, case: str, depth: int,
        semi: bool) -> None:
    tiny = request.getfixturevalue(case)
    # a long look-ahead on `revisits` lets a target taken inside the tree
    # come back deeper down (an earlier state merging got this wrong)
    h = {"tiny": 60.0, "revisits": 200.0}[case]
    gamma = 0.99 if semi else 0.9
    am = ActionModel(tiny, h)
    fs = ForwardSearch(am, depth, gamma, semi)
    rng = np.random.default_rng(1)
    for _ in range(20):
        taken = rng.random(tiny.num_targets) < 0.3
        last = int(rng.integers(-1, tiny.num_collects))
        root = am.root_actions(last, taken)
        a, v = fs.best_action(last, root, taken)
        if root.size == 0:
            assert a == -1
            continue
        q = [q_value(tiny, last, b, taken, depth, h, gamma, semi)
             for b in root.tolist()]
        assert v == pytest.approx(max(q))
        assert a == int(root[int(np.argmax(q))]) or q[
            root.tolist().index(a)] == pytest.approx(max(q))


@pytest.mark.parametrize("depth", [1, 2, 3, 4])
def test_forward_search_plans_are_feasible(small: Instance,
                                           depth: int) -> None:
    res = solve(small, "mdp", depth=depth, horizon=90.0,
                semi_markov=depth % 2 == 0, discount=0.99)
    assert is_feasible(res.plan, small)
    assert res.objective_kind == "expected"
    assert len(res.plan) > 0


def test_breadth_prunes_below_the_root_only(small: Instance) -> None:
    full = solve(small, "mdp", depth=3, horizon=90.0)
    wide = solve(small, "mdp", depth=3, horizon=90.0, breadth=10_000)
    assert wide.plan.collects.tolist() == full.plan.collects.tolist()
    narrow = solve(small, "mdp", depth=3, horizon=90.0, breadth=2)
    assert is_feasible(narrow.plan, small)
    # depth 1 has no state below the root: breadth changes nothing
    assert solve(small, "mdp", depth=1, breadth=1).plan.collects.tolist() \
        == solve(small, "mdp", depth=1).plan.collects.tolist()


def test_level_cap_keeps_the_best_actions(small: Instance) -> None:
    full = solve(small, "mdp", depth=3, horizon=90.0)
    assert full.details["capped_levels"] == 0
    # a budget of 0 actions caps every level below the root to the
    # floor of 8 actions a state: the breadth-8 search, step for step
    capped = ForwardSearch(ActionModel(small, 90.0), 3, 0.95, False,
                           level_elements=0)
    plan, _ = capped.plan()
    assert capped.capped_levels > 0
    assert plan == solve(small, "mdp", depth=3, horizon=90.0,
                         breadth=8).plan.collects.tolist()
    assert plan != full.plan.collects.tolist()


def test_time_limit_falls_back_to_depth_one_and_covers_the_day(
        small: Instance) -> None:
    # a limit already spent: every step is behind the pace, so every step
    # is the depth-1 rule, and the plan still covers the whole day (or is
    # the greedy plan, where that is better: the floor of a cut run)
    res = solve(small, "mdp", depth=3, horizon=90.0, time_limit=1e-9)
    depth1 = solve(small, "mdp", depth=1, horizon=90.0)
    w = small.collect_reward * small.p
    floor, used = at_least_greedy(small, depth1.plan.collects, w)
    assert res.plan.collects.tolist() == floor.tolist()
    assert res.details["greedy_floor"] is used
    assert res.termination.value == "time_limit"
    assert res.details["fallback_steps"] == len(depth1.plan)
    assert is_feasible(res.plan, small)
    roomy = solve(small, "mdp", depth=3, horizon=90.0, time_limit=600.0)
    assert roomy.details["fallback_steps"] == 0
    assert roomy.termination.value == "heuristic"
    assert roomy.plan.collects.tolist() == solve(
        small, "mdp", depth=3, horizon=90.0).plan.collects.tolist()


def test_chain_takes_everything() -> None:
    res = solve(chain_instance(6), "mdp", depth=3, horizon=15.0)
    assert res.plan.collects.tolist() == list(range(6))


def test_compiled_relevance_filter_equals_the_numpy_rule():
    # a target of a state's set is kept when one of its collects starts
    # within [t0, t0 + span] (keys target * tspan + start); rows come back
    # sorted decreasingly, padding (-1) last
    from tasking_opt.solvers.mdp.forward import _relevant_sorted

    rng = np.random.default_rng(4)
    tkeys = np.sort(rng.uniform(0, 1000, 300))
    rows = rng.integers(-1, 30, size=(200, 4))
    t0 = np.maximum(rows, 0) * 30.0 + rng.uniform(0, 40, (200, 1))
    tkeys = np.sort(np.concatenate([tkeys, t0.ravel()[:50] + 3.0]))
    span = 5.0
    pos = np.searchsorted(tkeys, t0, side="left")
    hit = tkeys[np.minimum(pos, tkeys.size - 1)]
    keep = (rows >= 0) & (pos < tkeys.size) & (hit <= t0 + span)
    want = -np.sort(-np.where(keep, rows, -1), axis=1)
    got = _relevant_sorted(rows, t0, tkeys, span)
    assert keep.any() and (~keep & (rows >= 0)).any()
    assert np.array_equal(got, want)
