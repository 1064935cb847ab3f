"""The ejection local search that polishes the MILP's warm start."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.evaluate import is_feasible
from tasking_opt.plan import Plan
from tasking_opt.solvers import solve
from tasking_opt.solvers.base import collect_weights
from tasking_opt.solvers.heuristics.greedy import greedy_plan
from tasking_opt.solvers.heuristics.local_search import eject_and_insert

from ...helpers import TINY
from .days import dense_day

# the depth-1 search on the slow-slew day takes 16-20 s a rule: on demand
_CASES = [
    pytest.param(seed, rate, rule, depth, marks=(
        [pytest.mark.slow] if (depth, rate) == (1, 0.3) else []))
    for depth in (0, 1) for rule in ("earliest", "probability")
    for seed, rate in ((0, 1.0), (1, 0.3), (2, 2.0))
]


@pytest.mark.parametrize("seed, rate, rule, depth", _CASES)
def test_polished_plan_is_feasible_and_never_worse(seed, rate, rule, depth):
    inst = dense_day(seed, rate)
    w = collect_weights(inst, "expected")
    p0 = greedy_plan(inst, rule)
    p1 = eject_and_insert(inst, p0, w, depth=depth)
    assert is_feasible(p1, inst)
    tgt = inst.collects.target[p1.collects]
    assert np.unique(tgt).size == tgt.size  # one collect per target
    assert w[p1.collects].sum() >= w[p0.collects].sum() - 1e-9


@pytest.mark.slow  # 38 s, most of it the MILP's proof
def test_polish_improves_crowded_days_and_stays_below_the_optimum():
    inst = dense_day(0)
    w = collect_weights(inst, "expected")
    p0 = greedy_plan(inst)
    p1 = eject_and_insert(inst, p0, w)
    # greedy by earliest end leaves reward on this day: the search must
    # recover some of it, and can never pass the proven optimum
    assert w[p1.collects].sum() > w[p0.collects].sum() + 1.0
    opt = solve(inst, solver="milp", method="direct", warm_start=False,
                gap=0.0, threads=1, time_limit=60)
    assert w[p1.collects].sum() <= opt.objective + 1e-9


@pytest.mark.parametrize("name", sorted(TINY))
def test_polish_on_tiny_days(name):
    inst = TINY[name]()
    w = collect_weights(inst, "expected")
    p1 = eject_and_insert(inst, greedy_plan(inst), w)
    assert is_feasible(p1, inst)


def test_polish_is_deterministic_and_stops_at_its_time_limit():
    inst = dense_day(1)
    w = collect_weights(inst, "expected")
    p0 = greedy_plan(inst)
    a = eject_and_insert(inst, p0, w)
    b = eject_and_insert(inst, p0, w)
    assert np.array_equal(a.collects, b.collects)
    # no time: the plan comes back as it was
    c = eject_and_insert(inst, p0, w, time_limit=0.0)
    assert np.array_equal(np.sort(c.collects), np.sort(p0.collects))


def test_polish_of_empty_plan_inserts_collects():
    inst = dense_day(2)
    w = collect_weights(inst, "expected")
    p = eject_and_insert(inst, Plan(np.zeros(0, dtype=np.int64)), w)
    assert is_feasible(p, inst)
    assert p.collects.size > 0


def test_iterated_search_is_seeded_and_never_below_one_polish():
    from tasking_opt.solvers.heuristics.local_search import iterated_ejection

    inst = dense_day(0)
    w = collect_weights(inst, "expected")
    p0 = greedy_plan(inst)
    once = eject_and_insert(inst, p0, w)
    a = iterated_ejection(inst, p0, w, kicks=20, seed=3)
    b = iterated_ejection(inst, p0, w, kicks=20, seed=3)
    assert is_feasible(a, inst)
    assert np.array_equal(a.collects, b.collects)
    assert w[a.collects].sum() >= w[once.collects].sum() - 1e-9
    none = iterated_ejection(inst, p0, w, kicks=0)
    assert np.array_equal(none.collects, once.collects)


def test_focused_kicks_keep_the_other_targets_part():
    from tasking_opt.solvers.heuristics.local_search import iterated_ejection
    from tasking_opt.solvers.milp.methods.components import target_components

    # focus on some conflict components: nothing there conflicts with the
    # rest, so the rest of the plan stays as it was
    inst, _ = random_instance(300, horizon=86400.0, seed=0)
    w = collect_weights(inst, "expected")
    start = greedy_plan(inst)
    tgt = inst.collects.target
    _, label, _ = target_components(inst)
    focus = label % 2 == 0
    assert focus.any() and not focus.all()
    got = iterated_ejection(inst, start, w, kicks=30, seed=0, focus=focus)
    assert is_feasible(got, inst)

    def keep(p):
        return sorted(int(c) for c in p.collects if not focus[tgt[c]])

    assert keep(got) == keep(start)
    assert w[got.collects].sum() >= w[start.collects].sum() - 1e-9


def test_kicks_stop_at_a_known_bound():
    from tasking_opt.solvers.heuristics.local_search import iterated_ejection

    inst, _ = random_instance(400, horizon=8 * 3600.0, seed=2)
    w = collect_weights(inst, "expected")
    start = greedy_plan(inst)
    once = iterated_ejection(inst, start, w, kicks=0)
    # a bound already met: no kick runs, whatever the kick count
    got = iterated_ejection(inst, start, w, kicks=10**6, stop_at=0.0)
    assert got.collects.tolist() == once.collects.tolist()


def test_gap_filling_past_its_deadline_keeps_the_plan():
    import time

    from tasking_opt.solvers.heuristics.local_search import fill_gaps

    inst = random_instance(60, horizon=4 * 3600.0, seed=5)[0]
    w = collect_weights(inst, "expected")
    plan = greedy_plan(inst).collects[::3]
    assert len(fill_gaps(inst, plan, w)) > len(plan)
    late = fill_gaps(inst, plan, w, deadline=time.monotonic() - 1.0)
    assert late.tolist() == plan.tolist()


def test_fill_gaps_stops_inside_a_gap_at_the_deadline(monkeypatch):
    # one gap over a whole day (an empty plan) held every insertion: the
    # deadline was read only between gaps
    import types

    import tasking_opt.solvers.heuristics.local_search as ls
    from tasking_opt.solvers.heuristics.local_search import fill_gaps

    inst, _ = random_instance(40, horizon=6 * 3600.0, seed=1)
    w = collect_weights(inst, "expected")
    assert fill_gaps(inst, np.zeros(0, dtype=np.int64), w).size > 1
    clock = iter([0.0] + [10.0] * 1000)  # past the deadline after one read
    monkeypatch.setattr(ls, "time", types.SimpleNamespace(
        monotonic=lambda: next(clock)))
    out = fill_gaps(inst, np.zeros(0, dtype=np.int64), w, deadline=5.0)
    assert out.size == 0
