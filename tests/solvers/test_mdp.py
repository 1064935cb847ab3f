"""The MDP solvers: action generation, forward search, MCTS."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.synthetic import chain_instance, random_instance
from tasking_opt.evaluate import is_feasible
from tasking_opt.exceptions import SolverError
from tasking_opt.instance import Instance
from tasking_opt.solvers import solve
from tasking_opt.solvers.mdp import ActionModel, ForwardSearch


@pytest.fixture(scope="module")
def small() -> Instance:
    """40 targets over 2 h: several passes, overlapping windows."""
    return random_instance(40, horizon=7200.0, seed=4)[0]


@pytest.fixture(scope="module")
def tiny() -> Instance:
    """6 targets over 15 min: small enough for a plain recursion."""
    return random_instance(6, horizon=900.0, seed=2,
                           window_duration=(20.0, 50.0))[0]


def direct_actions(inst: Instance, last: int, taken: np.ndarray,
                   horizon: float) -> np.ndarray:
    """The action rule written out from the full successor lists.

    Untaken successors of ``last`` starting at most ``horizon`` after it
    ends; if there are none, the window is moved to the earliest untaken
    successor's start. Sorted by start.
    """
    c = inst.collects
    if last < 0:
        succ = np.arange(inst.num_collects)
        t0 = c.start.min()
    else:
        succ = inst.successors(last)
        t0 = c.end[last]
    succ = succ[~taken[c.target[succ]]]
    if succ.size == 0:
        return succ
    near = succ[c.start[succ] <= t0 + horizon]
    if near.size == 0:
        t1 = c.start[succ].min()
        near = succ[c.start[succ] <= t1 + horizon]
    return near[np.lexsort((near, c.start[near]))]


def greedy_rule(inst: Instance, horizon: float) -> list[int]:
    """Depth 1 stated directly: among the actions take the largest
    p x reward, ties the earliest start (then the lowest index)."""
    taken = np.zeros(inst.num_targets, dtype=bool)
    pv = inst.collect_reward * inst.p
    plan, last = [], -1
    while True:
        acts = direct_actions(inst, last, taken, horizon)
        if acts.size == 0:
            return plan
        a = int(acts[np.flatnonzero(pv[acts] == pv[acts].max())[0]])
        plan.append(a)
        taken[inst.collects.target[a]] = True
        last = a


def q_value(inst: Instance, last: int, a: int, taken: np.ndarray,
            depth: int, horizon: float, gamma: float, semi: bool) -> float:
    """Q_d(s, a) by plain recursion over the MDP (both outcomes)."""
    c = inst.collects
    p, r = inst.p[a], inst.collect_reward[a]
    t_s = c.end[last] if last >= 0 else c.start.min()
    g = gamma ** max(c.start[a] - t_s, 0.0) if semi else gamma
    if depth == 1:
        return p * r

    def u(taken2: np.ndarray) -> float:
        acts = inst.successors(a)
        acts = acts[~taken2[c.target[acts]]]
        acts = acts[c.start[acts] <= c.end[a] + horizon]
        return max((q_value(inst, a, b, taken2, depth - 1, horizon, gamma,
                            semi) for b in acts.tolist()), default=0.0)

    won = taken.copy()
    won[c.target[a]] = True
    return p * r + g * (p * u(won) + (1 - p) * u(taken))


@pytest.fixture(scope="module")
def revisits() -> Instance:
    """3 targets with several passes in 10 min: a target collected inside
    the search tree comes back within the look-ahead."""
    return random_instance(3, horizon=600.0, seed=5, windows_per_target=4.0,
                           window_duration=(12.0, 30.0))[0]


# -- action generation -------------------------------------------------------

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


# -- forward search ----------------------------------------------------------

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


def test_level_cap_keeps_the_best_actions(
        small: Instance, monkeypatch: pytest.MonkeyPatch) -> None:
    from tasking_opt.solvers.mdp import forward

    full = solve(small, "mdp", depth=3, horizon=90.0)
    assert full.details["capped_levels"] == 0
    # a budget of 0 actions caps every level below the root to the
    # floor of 8 actions a state: the breadth-8 search, step for step
    monkeypatch.setattr(forward, "LEVEL_ELEMENTS", 0)
    capped = solve(small, "mdp", depth=3, horizon=90.0)
    assert capped.details["capped_levels"] > 0
    assert capped.plan.collects.tolist() == solve(
        small, "mdp", depth=3, horizon=90.0, breadth=8).plan.collects.tolist()
    assert capped.plan.collects.tolist() != full.plan.collects.tolist()


def test_bounded_caches_change_no_decision(
        small: Instance, monkeypatch: pytest.MonkeyPatch) -> None:
    from tasking_opt.solvers.mdp import actions

    ref = solve(small, "mdp", depth=3, horizon=90.0).plan.collects.tolist()
    # one bound for both caches (candidates and value order)
    monkeypatch.setattr(actions, "CACHE_ELEMENTS", 50)
    assert solve(small, "mdp", depth=3,
                 horizon=90.0).plan.collects.tolist() == ref


def test_time_limit_falls_back_to_depth_one_and_covers_the_day(
        small: Instance) -> None:
    # a limit already spent: every step is behind the pace, so every step
    # is the depth-1 rule, and the plan still covers the whole day
    res = solve(small, "mdp", depth=3, horizon=90.0, time_limit=1e-9)
    greedy = solve(small, "mdp", depth=1, horizon=90.0)
    assert res.plan.collects.tolist() == greedy.plan.collects.tolist()
    assert res.termination.value == "time_limit"
    assert res.details["fallback_steps"] == len(res.plan)
    assert is_feasible(res.plan, small)
    roomy = solve(small, "mdp", depth=3, horizon=90.0, time_limit=600.0)
    assert roomy.details["fallback_steps"] == 0
    assert roomy.termination.value == "heuristic"
    assert roomy.plan.collects.tolist() == solve(
        small, "mdp", depth=3, horizon=90.0).plan.collects.tolist()


def test_chain_takes_everything() -> None:
    res = solve(chain_instance(6), "mdp", depth=3, horizon=15.0)
    assert res.plan.collects.tolist() == list(range(6))


# -- MCTS --------------------------------------------------------------------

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


# -- options -----------------------------------------------------------------

@pytest.mark.parametrize(
    ("solver", "opts", "msg"),
    [
        ("mdp", {"depth": 0}, "depth"),
        ("mdp", {"depth": 5}, "depth"),
        ("mdp", {"horizon": -1.0}, "horizon"),
        ("mdp", {"discount": 0.0}, "discount"),
        ("mdp", {"discount": 1.5}, "discount"),
        ("mdp", {"breadth": -1}, "breadth"),
        ("mcts", {"iterations": 0}, "iterations"),
        ("mcts", {"exploration": -1.0}, "exploration"),
        ("mcts", {"rollout": "smart"}, "rollout"),
        ("mcts", {"horizon": float("inf")}, "horizon"),
    ],
)
def test_bad_options_are_refused(solver: str, opts: dict, msg: str) -> None:
    with pytest.raises(SolverError, match=msg):
        solve(chain_instance(3), solver, **opts)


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
