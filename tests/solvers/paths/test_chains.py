"""The graph solver: reduced DAG, longest paths, paper method, Lagrangian."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.synthetic import chain_instance, random_instance
from tasking_opt.solvers.graph import repair
from tasking_opt.solvers.paths.chains import (
    ChainStructure,
    chain_values,
    longest_chain,
    longest_chain_no_return,
)
from tasking_opt.solvers.paths.values import PathValues

from .oracles import best_plan_value, reference, structures


@pytest.mark.parametrize("case", range(8))
def test_chain_dp_equals_the_explicit_arc_dp(case: int) -> None:
    cs = list(structures())[case]
    rng = np.random.default_rng(case)
    for signed in (False, True):
        w = rng.uniform(-0.6 if signed else 0.0, 1.0, cs.size)
        f_ref, g_ref, S = reference(cs, w)
        value, path, g = longest_chain(cs, w)
        f = chain_values(cs, w)
        np.testing.assert_allclose(g, g_ref, atol=1e-12)
        np.testing.assert_allclose(f, f_ref, atol=1e-12)
        assert value == pytest.approx(max(0.0, g_ref.max()), abs=1e-12)
        assert float(w[path].sum()) == pytest.approx(value, abs=1e-12)
        # a chain: every collect may follow the one before (transitivity
        # covers the zero-weight collects left out)
        assert S[path[:-1], path[1:]].all()


def test_global_chains_are_feasible_sequences() -> None:
    inst = random_instance(40, horizon=6 * 3600.0, seed=5)[0]
    cs = ChainStructure.from_transitions(inst.transitions, inst.collects.start)
    w = np.random.default_rng(0).uniform(0, 1, inst.num_collects)
    _, path, _ = longest_chain(cs, w)
    assert path.size > 1
    assert inst.may_follow(path[:-1], path[1:]).all()


def test_chain_instance_takes_every_positive_collect() -> None:
    inst = chain_instance(4)
    cs = ChainStructure.from_transitions(inst.transitions, inst.collects.start)
    value, path, _ = longest_chain(cs, np.array([1.0, 0.0, -2.0, 2.0]))
    assert value == 3.0
    assert path.tolist() == [0, 3]
    f = chain_values(cs, np.array([1.0, 0.0, -2.0, 2.0]))
    assert f.tolist() == [1.0, 1.0, -1.0, 3.0]


def test_all_negative_weights_give_the_empty_chain() -> None:
    inst = chain_instance(3)
    cs = ChainStructure.from_transitions(inst.transitions, inst.collects.start)
    value, path, g = longest_chain(cs, -np.ones(3))
    assert value == 0.0 and path.size == 0
    assert (g == -1.0).all()


def test_empty_structure() -> None:
    inst = random_instance(10, seed=1)[0]
    pv = PathValues(inst, np.zeros(0, dtype=np.int64))
    f, g, best, path = pv.values(np.zeros(0))
    assert best == 0.0 and path.size == 0 and f.size == 0 and g.size == 0


@pytest.mark.parametrize("seed", range(12))
def test_no_return_chain_bounds_every_plan_and_is_tighter(seed: int) -> None:
    """For any weights the no-return chain is worth at least every feasible
    plan (a valid relaxation) and at most the plain chain; its path is a
    chain worth exactly its value."""
    inst = random_instance(6, horizon=1800.0, seed=seed,
                           windows_per_target=2.0,
                           window_duration=(40.0, 90.0))[0]
    pv = PathValues(inst)
    rng = np.random.default_rng(seed)
    for _ in range(6):
        w = rng.uniform(-1.0, 1.0, inst.num_collects)
        best_plan = best_plan_value(inst, w)
        value, path = longest_chain_no_return(pv.chains, w)
        plain, _, _ = longest_chain(pv.chains, w)
        assert value >= best_plan - 1e-9
        assert value <= plain + 1e-9
        assert float(w[path].sum()) == pytest.approx(value, abs=1e-9)
        if path.size > 1:
            assert inst.may_follow(path[:-1], path[1:]).all()


def test_no_return_chain_forbids_a_return_into_the_window_just_left() -> None:
    # the plain chain takes X, Y, X inside one window of X; the no-return
    # chain may not, so it is strictly lower on some weights
    inst = random_instance(4, horizon=1800.0, seed=3,
                           window_duration=(150.0, 200.0),
                           collect_step=5.0)[0]
    cs = PathValues(inst).chains
    rng = np.random.default_rng(0)
    strict = 0
    for _ in range(20):
        w = rng.uniform(0.0, 1.0, inst.num_collects)
        value, _ = longest_chain_no_return(cs, w)
        plain, _, _ = longest_chain(cs, w)
        strict += value < plain - 1e-9
    assert strict > 0


def test_repair_keeps_the_best_collect_per_target() -> None:
    out = repair([0, 1, 2, 3], np.array([0, 1, 0, 1]),
                 np.array([1.0, 2.0, 3.0, 2.0]))
    assert out.tolist() == [1, 2]
