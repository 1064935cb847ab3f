"""The reduced transition DAG and its longest paths (own DP and networkx)."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from tasking_opt.engine.synthetic import chain_instance, random_instance
from tasking_opt.solvers.graph import (
    DagArrays,
    collect_weights,
    longest_path,
    longest_path_nx,
    reduced_dag,
    to_networkx,
)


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


def test_plain_longest_path_repeats_targets_on_repeat_instances() -> None:
    # why the paper's check or the relaxation is needed at all
    inst, _ = random_instance(30, horizon=3600.0, seed=0)
    arrays = DagArrays(inst.transitions, inst.collects.start)
    _, path = longest_path(arrays, collect_weights(inst, "nominal"))
    tgt = inst.collects.target[path]
    assert len(set(tgt.tolist())) < len(path)
