"""The MDP rules written out directly, as references for the vectorised search."""

from __future__ import annotations

import numpy as np

from tasking_opt.instance import Instance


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


def q_state(inst: Instance, a: int, taken: np.ndarray, depth: int,
            horizon: float, gamma: float, p: np.ndarray) -> float:
    """Q_d(s, a) of the paper's code (SatelliteTasking.jl
    ``mdp_select_action``) by plain recursion: R(s) + gamma p(a)
    [U_{d-1}(success) + U_{d-1}(failure)], R(s) the reward of the
    collected targets minus that of the others, U_0 = 0, a state without
    actions -inf (p = 0 times -inf counts as -inf, never picked)."""
    c = inst.collects
    r = inst.targets.reward
    value = float(r[taken].sum() - r[~taken].sum())
    if depth == 1:
        return value

    def u(taken2: np.ndarray) -> float:
        acts = inst.successors(a)
        acts = acts[~taken2[c.target[acts]]]
        acts = acts[c.start[acts] <= c.end[a] + horizon]
        return max((q_state(inst, b, taken2, depth - 1, horizon, gamma, p)
                    for b in acts.tolist()), default=-np.inf)

    won = taken.copy()
    won[c.target[a]] = True
    with np.errstate(invalid="ignore"):
        term = gamma * p[a] * (u(won) + u(taken))
    return -np.inf if np.isnan(term) else value + term
