"""Forward search with scenario memory (backup collects) and the paper's
rules (value=state, probability=one, actions=paper)."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from tasking_opt.engine.agility import build_transitions
from tasking_opt.evaluate import is_feasible, realised_rewards
from tasking_opt.exceptions import SolverError
from tasking_opt.instance import Collects, Instance, Metadata, Targets, Windows
from tasking_opt.plan import Plan
from tasking_opt.solvers import solve
from tasking_opt.solvers.mdp import ActionModel, ForwardSearch, MemorySearch
from tasking_opt.solvers.mdp.memory import ScenarioBits, popcount
from tasking_opt.transitions import SlewModel

from .reference import q_state


def _scenario_value(inst: Instance, seq: list[int], m: int) -> float:
    """The shared scorer's planning mean of a collect sequence."""
    plan = Plan(np.asarray(seq, dtype=np.int64), max_collects_per_target=m)
    return float(realised_rewards(plan, inst).mean()) if seq else 0.0


def _best_gain(inst: Instance, fs: MemorySearch, seq: list[int], last: int,
               depth: int, m: int) -> float:
    """Brute force: the best scenario value a sequence of at most
    ``depth`` more collects adds to ``seq`` (the search's rules: the
    root's full targets stay out, m collects a target, one a window)."""
    if depth == 0:
        return 0.0
    c = inst.collects
    base = _scenario_value(inst, seq, m)
    best = 0.0
    for b in fs.model.candidates(last).tolist():
        t = c.target[b]
        mine = [x for x in seq if c.target[x] == t]
        if fs.full[t] or len(mine) >= m or any(
                c.window[x] == c.window[b] for x in mine):
            continue
        gain = _scenario_value(inst, [*seq, b], m) - base
        best = max(best, gain + _best_gain(inst, fs, [*seq, b], b,
                                           depth - 1, m))
    return best


@pytest.mark.parametrize("m", [2, 3])
@pytest.mark.parametrize("depth", [1, 2, 3])
def test_memory_value_is_the_exact_scenario_value(revisits: Instance,
                                                  m: int, depth: int):
    # gamma = 1: the root's value is what its best d collects add to the
    # scorer's planning mean, from random committed states
    am = ActionModel(revisits, 200.0)
    fs = MemorySearch(am, depth, 1.0, False, m)
    rng = np.random.default_rng(3)
    checked = 0
    for _ in range(12):
        fs.reset()
        seq: list[int] = []
        last = -1
        for _ in range(int(rng.integers(0, 4))):
            root = fs.root_actions(last)
            if root.size == 0:
                break
            last = int(root[int(rng.integers(root.size))])
            seq.append(last)
            fs.commit(last)
        root = fs.root_actions(last)
        if root.size == 0:
            continue
        _, v = fs.best_action_memory(last, root)
        assert v == pytest.approx(
            _best_gain(revisits, fs, seq, last, depth, m), abs=1e-9)
        checked += 1
    assert checked >= 8


def test_a_plan_within_the_depth_scores_its_search_value(revisits):
    # a day short enough for one depth-4 decision to see the whole plan:
    # the plan's planning mean (the shared scorer) is the first value
    inst = revisits
    start = inst.collects.start
    keep = np.flatnonzero(start < start.min() + 150.0)
    day = _sub(inst, keep)
    res = solve(day, "mdp", depth=4, discount=1.0, horizon=200.0,
                max_collects_per_target=2)
    fs = MemorySearch(ActionModel(day, 200.0), 4, 1.0, False, 2)
    _, v = fs.best_action_memory(-1, fs.root_actions(-1))
    assert 0 < len(res.plan) <= 4
    assert res.score.planning_mean == pytest.approx(v)
    assert res.objective_kind == "scenario"


def _sub(inst: Instance, keep: np.ndarray) -> Instance:
    """The collects ``keep`` of ``inst`` (their windows), rebuilt."""
    c = inst.collects
    w_old = np.unique(c.window[keep])
    w_new = np.searchsorted(w_old, c.window[keep])
    trans, _ = build_transitions(w_new, c.start[keep], c.end[keep],
                                 c.los_start[keep], c.los_end[keep],
                                 inst.slew, w_old.size)
    w = inst.windows
    return Instance(
        inst.targets,
        Windows(w.target[w_old], w.start[w_old], w.end[w_old]),
        Collects(c.target[keep], w_new, c.start[keep], c.end[keep],
                 c.los_start[keep], c.los_end[keep]),
        inst.slew, trans, inst.feasible[keep], inst.meta)


def _two_looks(second: list[int]) -> Instance:
    """Target 0 seen twice (t = 0 and t = 1000 s), target 1 in between;
    the first look of target 0 is feasible in scenarios 0-4, the second
    in ``second``; target 1 everywhere."""
    start = np.array([0.0, 500.0, 1000.0])
    end = start + 3.0
    los = np.tile([0.0, 0.0, -1.0], (3, 1))
    slew = SlewModel(rate=1.0, settle=1.0)
    win = np.arange(3)
    trans, _ = build_transitions(win, start, end, los, los, slew, 3)
    feas = np.zeros((3, 10), dtype=bool)
    feas[0, :5] = True
    feas[1] = True
    feas[2, second] = True
    return Instance(
        Targets(("A", "B"), np.zeros(2), np.array([0.0, 10.0]), np.zeros(2),
                np.ones(2)),
        Windows(np.array([0, 1, 0]), start, end + 7.0),
        Collects(np.array([0, 1, 0]), win, start, end, los, los),
        slew, trans, feas,
        Metadata(name="two-looks", epoch="2024-06-01T00:00:00Z",
                 horizon=1100.0))


def test_a_backup_is_taken_only_when_it_adds_scenarios():
    new = _two_looks(list(range(3, 10)))  # adds scenarios 5-9
    res = solve(new, "mdp", max_collects_per_target=2)
    assert res.plan.collects.tolist() == [0, 1, 2]
    assert res.score.planning_mean == pytest.approx(2.0)
    assert is_feasible(res.plan, new)
    same = _two_looks([0, 2, 4])  # inside what the first look captured
    res = solve(same, "mdp", max_collects_per_target=2)
    assert res.plan.collects.tolist() == [0, 1]
    # with m = 1 no backup, however many scenarios it would add
    assert solve(new, "mdp").plan.collects.tolist() == [0, 1]


@pytest.mark.parametrize("m", [2, 3])
def test_plans_with_backups_pass_the_scorer(small: Instance, m: int):
    res = solve(small, "mdp", depth=3, max_collects_per_target=m)
    assert is_feasible(res.plan, small)
    assert res.plan.max_collects_per_target == m
    counts = np.bincount(small.collects.target[res.plan.collects])
    assert counts.max() > 1 and counts.max() <= m
    one = solve(small, "mdp", depth=3)
    assert res.score.planning_mean > one.score.planning_mean
    again = solve(small, "mdp", depth=3, seed=5,
                  max_collects_per_target=m)
    assert again.plan.collects.tolist() == res.plan.collects.tolist()


def test_mcts_plans_backups(small: Instance):
    new = _two_looks(list(range(3, 10)))
    res = solve(new, "mcts", iterations=8, max_collects_per_target=2)
    assert res.plan.collects.tolist() == [0, 1, 2]
    same = _two_looks([0, 2, 4])
    assert solve(same, "mcts", iterations=8, max_collects_per_target=2
                 ).plan.collects.tolist() == [0, 1]
    a = solve(small, "mcts", iterations=8, seed=2,
              max_collects_per_target=2)
    assert is_feasible(a.plan, small) and a.plan.max_collects_per_target == 2
    b = solve(small, "mcts", iterations=8, seed=2,
              max_collects_per_target=2)
    assert b.plan.collects.tolist() == a.plan.collects.tolist()


def test_m1_is_todays_plan(small: Instance):
    # the plans before scenario memory existed, pinned by their hash
    want = {3: "30290c08dd3e", 2: "7d676ad15ed2"}
    for depth, digest in want.items():
        kw = {"semi_markov": True, "discount": 0.995} if depth == 2 else {}
        res = solve(small, "mdp", depth=depth, max_collects_per_target=1,
                    **kw)
        got = hashlib.sha1(res.plan.collects.tobytes()).hexdigest()[:12]
        assert got == digest
        assert res.objective_kind == "expected"


def test_scenario_bits_pack_every_scenario():
    rng = np.random.default_rng(0)
    for k in (1, 63, 64, 65, 100, 130):
        feas = rng.random((7, k)) < 0.4
        sb = ScenarioBits(feas)
        assert sb.words.shape == (7, -(-k // 64))
        np.testing.assert_array_equal(sb.count, feas.sum(axis=1))
        # bit k of the words is scenario k
        for i in range(7):
            bits = [(int(sb.words[i, j // 64]) >> (j % 64)) & 1
                    for j in range(k)]
            assert bits == feas[i].astype(int).tolist()
        assert popcount(sb.words[:2] & ~sb.words[2:4]).tolist() == (
            (feas[:2] & ~feas[2:4]).sum(axis=1)).tolist()


# -- the paper's rules ----------------------------------------------------
def test_state_value_at_depth_one_takes_the_earliest_action(small):
    # every action of a state ties under the paper's rule: the walk takes
    # the first (earliest) of its actions at each step
    res = solve(small, "mdp", depth=1, value="state")
    am = ActionModel(small, 120.0)
    taken = np.zeros(small.num_targets, dtype=bool)
    walk, last = [], -1
    while (root := am.root_actions(last, taken)).size:
        last = int(root[0])
        walk.append(last)
        taken[small.collects.target[last]] = True
    assert res.plan.collects.tolist() == walk


@pytest.mark.parametrize("depth", [2, 3])
@pytest.mark.parametrize("probability", ["planning", "one"])
def test_state_value_equals_the_papers_recursion(tiny: Instance, depth: int,
                                                 probability: str):
    am = ActionModel(tiny, 60.0)
    fs = ForwardSearch(am, depth, 0.7, False, value="state",
                       probability=probability)
    p = tiny.p if probability == "planning" else np.ones(tiny.num_collects)
    rng = np.random.default_rng(2)
    for _ in range(15):
        taken = rng.random(tiny.num_targets) < 0.3
        last = int(rng.integers(-1, tiny.num_collects))
        root = am.root_actions(last, taken)
        if root.size == 0:
            continue
        _, v = fs.best_action(last, root, taken)
        q = [q_state(tiny, b, taken, depth, 60.0, 0.7, p)
             for b in root.tolist()]
        assert v == pytest.approx(max(q))


def test_probability_one_and_paper_actions(small: Instance):
    # p = 1: depth 1 takes the largest reward, ties the earliest; with
    # equal rewards that is the earliest action
    one = solve(small, "mdp", depth=1, probability="one")
    state = solve(small, "mdp", depth=1, value="state")
    if np.ptp(small.targets.reward) == 0:
        assert one.plan.collects.tolist() == state.plan.collects.tolist()
    assert is_feasible(one.plan, small)
    # actions=paper looks 7200 s ahead whatever the horizon
    a = solve(small, "mdp", depth=1, actions="paper", horizon=30.0)
    b = solve(small, "mdp", depth=1, horizon=7200.0)
    assert a.plan.collects.tolist() == b.plan.collects.tolist()
    assert a.plan.collects.tolist() != solve(
        small, "mdp", depth=1, horizon=30.0).plan.collects.tolist()


@pytest.mark.parametrize(
    ("opts", "msg"),
    [({"value": "best"}, "value"), ({"probability": "half"}, "probability"),
     ({"actions": "all"}, "actions"),
     ({"max_collects_per_target": 0}, "max_collects_per_target"),
     ({"value": "state", "max_collects_per_target": 2}, "value")])
def test_bad_memory_and_paper_options_are_refused(opts, msg):
    from tasking_opt.engine.synthetic import chain_instance

    with pytest.raises(SolverError, match=msg):
        solve(chain_instance(3), "mdp", **opts)
