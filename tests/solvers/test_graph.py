"""The graph solver: reduced DAG, longest paths, paper method, Lagrangian."""

from __future__ import annotations

from functools import cache

import networkx as nx
import numpy as np
import pytest

from tasking_opt.engine.synthetic import chain_instance, random_instance
from tasking_opt.evaluate import is_feasible
from tasking_opt.exceptions import SolverError
from tasking_opt.instance import Instance
from tasking_opt.plan import Plan
from tasking_opt.solvers import solve
from tasking_opt.solvers.base import SolutionStatus
from tasking_opt.solvers.graph import (
    DagArrays,
    collect_weights,
    longest_path,
    longest_path_nx,
    paper_longest_path,
    reduced_dag,
    repair,
    to_networkx,
)


def brute_force(instance: Instance, weights: np.ndarray) -> float:
    """Exact optimum by enumeration: best(last, targets taken), memoised.

    The future of a partial plan depends only on its last collect and the
    targets it took, so the memo is exact; fine for a dozen targets.
    """
    c = instance.collects
    n = instance.num_collects
    succ = [instance.successors(a) for a in range(n)]
    tgt = c.target.tolist()

    @cache
    def best(last: int, mask: int) -> float:
        cand = range(n) if last < 0 else succ[last].tolist()
        out = 0.0
        for b in cand:
            if not mask >> tgt[b] & 1 and weights[b] > 0:
                out = max(out, weights[b] + best(b, mask | 1 << tgt[b]))
        return out

    return best(-1, 0)


def single_collect_instance(seed: int) -> Instance:
    """Ten targets with one short window (one collect) each, in 10 min."""
    inst, _ = random_instance(10, horizon=600.0, seed=seed,
                              windows_per_target=0.0,
                              window_duration=(5.0, 12.0))
    assert inst.num_collects == inst.num_targets
    return inst


def repeat_instance(seed: int) -> Instance:
    """Five targets, one or more windows with several collects each."""
    inst, _ = random_instance(5, horizon=900.0, seed=seed,
                              window_duration=(20.0, 40.0))
    return inst


# -- the reduced DAG ---------------------------------------------------------

@pytest.mark.parametrize("seed", [0, 1, 2])
def test_reduced_dag_paths_are_exactly_the_transitions(seed: int) -> None:
    inst, _ = random_instance(30, horizon=3600.0, seed=seed)
    dag = reduced_dag(inst.transitions)
    g = to_networkx(dag)
    n = inst.num_collects
    assert nx.is_directed_acyclic_graph(g)
    for a in range(n):
        # take nodes reachable from c_a through chain nodes only
        seen, stack, reach = set(), [v for v in g.successors(a)], set()
        while stack:
            v = stack.pop()
            if v in seen:
                continue
            seen.add(v)
            if v < n:
                reach.add(v)
            else:
                stack.extend(g.successors(v))
        expect = set(np.flatnonzero(
            inst.may_follow(np.full(n, a), np.arange(n))).tolist())
        assert reach == expect, a


def test_reduced_dag_is_much_smaller_than_the_pair_list() -> None:
    inst, _ = random_instance(200, horizon=4 * 3600.0, seed=0)
    dag = reduced_dag(inst.transitions)
    n, nnz = inst.num_collects, inst.transitions.num_entries
    assert dag.num_edges <= nnz + 5 * n
    assert dag.num_full_pairs == int(inst.transitions.num_successors().sum())
    assert dag.num_edges * 10 < dag.num_full_pairs


def test_networkx_needs_nonnegative_weights() -> None:
    dag = reduced_dag(chain_instance(3).transitions)
    with pytest.raises(ValueError, match=">= 0"):
        to_networkx(dag, np.array([1.0, -1.0, 1.0]))


# -- longest paths -----------------------------------------------------------

@pytest.mark.parametrize("seed", range(4))
def test_own_dp_equals_networkx_longest_path(seed: int) -> None:
    inst, _ = random_instance(30, horizon=3600.0, seed=seed)
    rng = np.random.default_rng(seed)
    w = rng.uniform(0, 1, inst.num_collects) * (rng.random(
        inst.num_collects) < 0.7)
    arrays = DagArrays(inst.transitions, inst.collects.start)
    val, path = longest_path(arrays, w)
    val_nx, path_nx = longest_path_nx(inst.transitions, w)
    g = to_networkx(reduced_dag(inst.transitions), w)
    assert val == pytest.approx(nx.dag_longest_path_length(g))
    assert val == pytest.approx(val_nx)
    assert val == pytest.approx(w[path].sum())
    assert inst.may_follow(path[:-1], path[1:]).all()
    assert inst.may_follow(path_nx[:-1], path_nx[1:]).all()


def test_repair_keeps_the_best_collect_per_target() -> None:
    out = repair([0, 1, 2, 3], np.array([0, 1, 0, 1]),
                 np.array([1.0, 2.0, 3.0, 2.0]))
    assert out.tolist() == [1, 2]


# -- the solver against brute force ------------------------------------------

@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("method", ["paper", "lagrangian"])
def test_one_collect_per_target_is_solved_exactly(seed: int,
                                                  method: str) -> None:
    inst = single_collect_instance(seed)
    opt = brute_force(inst, collect_weights(inst, "expected"))
    res = solve(inst, "graph", method=method)
    assert res.objective == pytest.approx(opt)
    if method == "lagrangian":
        assert res.bound == pytest.approx(opt)
        assert res.status is SolutionStatus.OPTIMAL


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("weights", ["nominal", "expected"])
@pytest.mark.parametrize("relaxation", ["no-return", "plain"])
def test_lagrangian_bound_and_plan_bracket_the_optimum(
        seed: int, weights: str, relaxation: str) -> None:
    inst = repeat_instance(seed)
    opt = brute_force(inst, collect_weights(inst, weights))
    res = solve(inst, "graph", method="lagrangian", weights=weights,
                warm="none", iterations=40, relaxation=relaxation)
    assert is_feasible(res.plan, inst)
    assert res.bound >= opt - 1e-9
    assert res.objective <= opt + 1e-9
    assert res.objective_kind == weights


@pytest.mark.parametrize("seed", range(5))
def test_paper_method_takes_each_target_once(seed: int) -> None:
    inst = repeat_instance(seed)
    w = collect_weights(inst, "expected")
    val, path = paper_longest_path(inst, w)
    tgt = inst.collects.target[path]
    assert len(set(tgt.tolist())) == len(path)
    assert is_feasible(Plan(path), inst)
    assert val == pytest.approx(w[path].sum())
    assert val <= brute_force(inst, w) + 1e-9


def paper_rule(instance: Instance, w: np.ndarray) -> float:
    """The paper's label DP over every pair, as SatelliteTasking.jl does."""
    c = instance.collects
    n = instance.num_collects
    val = np.zeros(n)
    seen: list[set[int]] = [set() for _ in range(n)]
    for j in np.argsort(c.start, kind="stable").tolist():
        best, arg = 0.0, -1
        for i in range(n):
            if (c.end[i] <= c.start[j] and instance.may_follow(i, j)
                    and int(c.target[j]) not in seen[i] and val[i] > best):
                best, arg = val[i], i
        val[j] = w[j] + best
        seen[j] = (seen[arg] if arg >= 0 else set()) | {int(c.target[j])}
    return float(val.max())


@pytest.mark.parametrize("seed", range(3))
def test_paper_method_equals_the_pairwise_rule(seed: int) -> None:
    inst, _ = random_instance(12, horizon=1800.0, seed=seed)
    # continuous weights: no ties, so both must pick the same labels
    w = np.random.default_rng(seed).uniform(0.5, 1.5, inst.num_collects)
    assert paper_longest_path(inst, w)[0] == pytest.approx(
        paper_rule(inst, w))


def test_networkx_backend_matches_the_dp() -> None:
    # equal longest paths may differ on ties, and so may the multipliers
    # after one step: compare the first bound
    inst, _ = random_instance(40, horizon=3600.0, seed=5)
    a = solve(inst, "graph", iterations=1, warm="none", init="zero",
              relaxation="plain")
    b = solve(inst, "graph", iterations=1, warm="none", init="zero",
              backend="networkx")
    assert b.details["relaxation"] == "plain"
    assert a.bound == pytest.approx(b.bound)
    assert is_feasible(b.plan, inst)


def test_no_return_relaxation_bounds_below_the_plain_path() -> None:
    # with lam = 0 the bound is the longest path itself: the no-return
    # chain is a restriction of the plain one, strictly shorter on a busy
    # day (it may not take X, Y, X in one window), and after the
    # subgradient it still bounds the MILP optimum from above
    inst, _ = random_instance(150, horizon=4 * 3600.0, seed=2)
    kw = {"iterations": 1, "warm": "none", "init": "zero"}
    plain = solve(inst, "graph", relaxation="plain", **kw)
    tight = solve(inst, "graph", **kw)
    assert tight.details["relaxation"] == "no-return"
    assert tight.bound < plain.bound - 1e-6
    opt = solve(inst, "milp", gap=0.0, threads=1)
    assert opt.status is SolutionStatus.OPTIMAL
    # from lam = 0 (from the trivial bound both stay there on this day)
    full = solve(inst, "graph", init="zero")
    assert opt.objective - 1e-9 <= full.bound < solve(
        inst, "graph", relaxation="plain", init="zero").bound
    assert is_feasible(full.plan, inst)


def test_plain_longest_path_repeats_targets_on_repeat_instances() -> None:
    # why the paper's check or the relaxation is needed at all
    inst, _ = random_instance(30, horizon=3600.0, seed=0)
    arrays = DagArrays(inst.transitions, inst.collects.start)
    _, path = longest_path(arrays, collect_weights(inst, "nominal"))
    tgt = inst.collects.target[path]
    assert len(set(tgt.tolist())) < len(path)


# -- options -----------------------------------------------------------------

@pytest.mark.parametrize(
    ("opts", "msg"),
    [
        ({"weights": "scenario"}, "weights"),
        ({"method": "dijkstra"}, "method"),
        ({"iterations": 0}, "iterations"),
        ({"step": 3.0}, "step"),
        ({"backend": "igraph"}, "backend"),
        ({"relaxation": "ng-route"}, "relaxation"),
        ({"backend": "networkx", "relaxation": "no-return"},
         "relaxation 'no-return' needs backend 'dp'"),
    ],
)
def test_bad_options_are_refused(opts: dict, msg: str) -> None:
    with pytest.raises(SolverError, match=msg):
        solve(chain_instance(3), "graph", **opts)


def test_paper_refuses_instances_over_its_memory_limit() -> None:
    inst, _ = random_instance(30, horizon=3600.0, seed=0)
    with pytest.raises(SolverError, match="lagrangian"):
        solve(inst, "graph", method="paper", max_memory=10.0)


def test_refuses_a_day_whose_lists_do_not_fit(monkeypatch, random8):
    """A day too big for the DP's lists gets one clear error, not an
    out-of-memory kill part way."""
    from tasking_opt.solvers import graph

    inst, _ = random8
    monkeypatch.setattr(graph, "available_memory", lambda: 1000)
    with pytest.raises(SolverError, match=r"graph: the longest-path DP .* "
                       r"more than the 0\.0 GB available"):
        solve(inst, solver="graph")
    monkeypatch.setattr(graph, "available_memory", lambda: None)
    assert solve(inst, solver="graph").plan is not None
