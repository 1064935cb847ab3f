"""Backup insertion: add second collects of planned targets where they fit.

A plan of one collect per target leaves gaps. A collect of a planned target
in another of its windows, which fits between the plan's neighbours at its
time, is a backup: it captures the target in the scenarios where the first
collect fails. :func:`insert_backups` adds, one at a time, the backup that
raises the objective most (the scenario mean, CVaR or their blend over the
planning scenarios), until none raises it. Every candidate is scored at
once with numpy per round.
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import NDArray

from ...evaluate import captures
from ...instance import Instance
from ...plan import Plan

__all__ = ["insert_backups", "objective_values"]


def objective_values(
    rewards: NDArray[np.float64], kind: str, alpha: float = 0.1,
    risk_weight: float = 1.0,
) -> NDArray[np.float64]:
    """Objective ``kind`` of each row of ``rewards`` (``(n, K)`` scenario
    rewards): the mean, the CVaR at ``alpha`` (fractional boundary
    scenario, as :func:`~tasking_opt.evaluate.cvar`) or mean +
    ``risk_weight`` x CVaR."""
    mean = rewards.mean(axis=1)
    if kind in ("expected", "scenario"):
        return mean
    k = rewards.shape[1]
    srt = np.sort(rewards, axis=1)
    n = alpha * k
    whole = int(np.floor(n + 1e-9))
    risk = srt[:, :whole].sum(axis=1)
    if whole < k and n - whole > 1e-9:
        risk = risk + (n - whole) * srt[:, whole]
    risk = risk / n
    return risk if kind == "cvar" else mean + risk_weight * risk


def insert_backups(
    instance: Instance, plan: Plan, max_per_target: int, kind: str,
    alpha: float = 0.1, risk_weight: float = 1.0, max_rounds: int = 10_000,
    deadline: float | None = None,
) -> Plan:
    """``plan`` with backups inserted greedily while they raise ``kind``.

    Parameters
    ----------
    instance, plan
        The day and a feasible plan.
    max_per_target
        Collects a target may hold (one per window).
    kind
        ``expected``/``scenario``, ``cvar`` or ``mean-risk``.
    alpha, risk_weight
        CVaR level and the weight of CVaR in ``mean-risk``.
    max_rounds
        Most backups added.
    deadline
        A :func:`time.monotonic` value: no round starts after it (each
        round leaves a feasible plan, so the plan held is returned).

    Returns
    -------
    Plan
        Feasible, with ``max_collects_per_target = max_per_target``.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> inst = chain_instance(3)
    >>> insert_backups(inst, Plan([0, 1, 2]), 2, "scenario").collects.tolist()
    [0, 1, 2]
    """
    c = instance.collects
    feas = instance.feasible
    k = instance.num_scenarios
    reward = instance.targets.reward
    chosen = np.asarray(plan.collects, dtype=np.int64)
    start = instance.chain_start  # chain order (time for one satellite)
    chosen = chosen[np.argsort(start[chosen], kind="stable")]
    m_plan = Plan(chosen, max_collects_per_target=max_per_target)
    targets, cap = captures(m_plan, instance)
    captured = np.zeros((instance.num_targets, k), dtype=bool)
    captured[targets] = cap
    count = np.bincount(c.target[chosen], minlength=instance.num_targets)
    used = np.zeros(instance.num_windows, dtype=bool)
    used[c.window[chosen]] = True
    total = reward @ captured.astype(np.float64)  # (K,) scenario rewards
    value = float(objective_values(total[None], kind, alpha,
                                   risk_weight)[0])
    for _ in range(max_rounds):
        if deadline is not None and time.monotonic() >= deadline:
            break
        t = c.target
        cand = np.flatnonzero((count[t] > 0) & (count[t] < max_per_target)
                              & ~used[c.window])
        if cand.size == 0:
            break
        new = feas[cand] & ~captured[t[cand]]
        some = new.any(axis=1)
        cand, new = cand[some], new[some]
        if cand.size == 0:
            break
        # where it would go in time order, and whether it fits there
        pos = np.searchsorted(start[chosen], start[cand], side="left")
        ok = np.ones(cand.size, dtype=bool)
        before = pos > 0
        ok[before] &= instance.may_follow(chosen[pos[before] - 1],
                                          cand[before])
        after = pos < chosen.size
        ok[after] &= instance.may_follow(cand[after], chosen[pos[after]])
        cand, new, pos = cand[ok], new[ok], pos[ok]
        if cand.size == 0:
            break
        rows = total[None, :] + reward[t[cand], None] * new
        got = objective_values(rows, kind, alpha, risk_weight)
        best = int(np.argmax(got))
        if got[best] <= value + 1e-9:
            break
        b = int(cand[best])
        chosen = np.insert(chosen, pos[best], b)
        captured[t[b]] |= feas[b]
        total = rows[best]
        value = float(got[best])
        count[t[b]] += 1
        used[c.window[b]] = True
    return Plan(chosen, max_collects_per_target=max_per_target)
