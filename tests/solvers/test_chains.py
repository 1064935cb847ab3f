"""The compiled chain DP against an explicit-arc reference DP.

The reference lists every arc the compact structure stands for (``b >=
far[a]``, or ``b`` in the tail of a window that a CSR entry of ``a``
enters) and runs the textbook O(n^2) DP in start order, so it shares no
code with the Fenwick tree, the lazy suffix maximum or the reverse entry
lists of :mod:`tasking_opt.solvers.paths.chains`.
"""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.synthetic import chain_instance, random_instance
from tasking_opt.solvers.paths.chains import (
    ChainStructure,
    chain_values,
    longest_chain,
    longest_chain_no_return,
)
from tasking_opt.solvers.paths.values import PathValues


def arcs(cs: ChainStructure) -> np.ndarray:
    """``(m, m)`` bool: ``b`` may follow ``a`` in the structure."""
    m = cs.size
    far = np.asarray(cs.far)
    ptr = np.asarray(cs.ptr)
    first = np.asarray(cs.first)
    win = np.zeros(m, dtype=int)
    win[1:] = np.cumsum(~cs.same_next[:-1])
    S = np.arange(m)[None, :] >= far[:, None]
    for a in range(m):
        for i in first[ptr[a]:ptr[a + 1]]:
            S[a, i:] |= win[i:] == win[i]
    return S


def reference(cs: ChainStructure, w: np.ndarray) -> tuple[np.ndarray, ...]:
    S = arcs(cs)
    m = cs.size
    f = np.zeros(m)
    g = np.zeros(m)
    for a in cs.order:  # increasing start: predecessors first
        pred = np.flatnonzero(S[:, a])
        f[a] = w[a] + max(0.0, f[pred].max() if pred.size else 0.0)
    for a in cs.order[::-1]:
        succ = np.flatnonzero(S[a])
        g[a] = w[a] + max(0.0, g[succ].max() if succ.size else 0.0)
    return f, g, S


def structures():
    for seed in range(4):
        inst = random_instance(30, horizon=4 * 3600.0, seed=seed,
                               slew_rate=0.3 + 0.4 * seed)[0]
        c = inst.collects
        yield ChainStructure.from_transitions(inst.transitions, c.start)
        # the target-aware local structure over a random subset
        rng = np.random.default_rng(seed)
        idx = np.sort(rng.choice(inst.num_collects,
                                 inst.num_collects * 2 // 3, replace=False))
        yield PathValues(inst, idx).chains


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


def best_plan_value(inst, w: np.ndarray) -> float:
    """Best weight of a feasible plan (a chain, one collect per target), by
    a DP over (last collect, set of targets taken): exact for few targets."""
    n, nt = inst.num_collects, inst.num_targets
    tgt = inst.collects.target
    order = np.argsort(inst.collects.start, kind="stable")
    F = inst.may_follow(np.arange(n)[:, None], np.arange(n)[None, :])
    V = np.full((n, 1 << nt), -np.inf)  # plan ending at c with target set S
    for c in order:
        bit = 1 << int(tgt[c])
        prev = V[F[:, c]].max(axis=0) if F[:, c].any() else np.full(
            1 << nt, -np.inf)
        prev[0] = 0.0  # c starts the plan
        for S in range(1 << nt):
            if not S & bit and prev[S] > -np.inf:
                V[c, S | bit] = max(V[c, S | bit], prev[S] + w[c])
    return max(0.0, float(V.max()))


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


@pytest.mark.parametrize("seed", range(3))
def test_whole_day_filter_equals_the_local_structure(seed: int) -> None:
    # the compiled own-target filter (whole day) and the numpy local
    # structure over every collect must keep exactly the same entries
    inst = random_instance(40, horizon=4 * 3600.0, seed=seed,
                           slew_rate=0.3 + 0.4 * seed)[0]
    lean = PathValues(inst).chains
    ref = PathValues(inst, np.arange(inst.num_collects)).chains
    assert np.asarray(lean.first).size < inst.transitions.num_entries
    for name in ("order", "far", "ptr", "first", "same_next"):
        np.testing.assert_array_equal(
            np.asarray(getattr(lean, name)), np.asarray(getattr(ref, name)),
            err_msg=name)
