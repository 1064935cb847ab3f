"""Exact references for small days: explicit-arc chain DPs, brute-force
optima and the paper's pairwise label rule."""

from __future__ import annotations

from functools import cache

import numpy as np

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.instance import Instance
from tasking_opt.solvers.paths.chains import ChainStructure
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
