"""Every feasible plan of a tiny instance (the optimum alone:
``tests/solvers/paths/oracles.py``)."""

from __future__ import annotations


def all_plans(inst) -> list[list[int]]:
    """Every feasible plan (chains, one collect per target), by DFS."""
    n = inst.num_collects
    tgt = inst.collects.target
    succ = {a: [int(b) for b in inst.successors(a)] for a in range(n)}
    out: list[list[int]] = []

    def dfs(plan: list[int], used: frozenset) -> None:
        out.append(plan)
        for b in succ[plan[-1]]:
            if tgt[b] not in used:
                dfs([*plan, b], used | {tgt[b]})

    for a in range(n):
        dfs([a], frozenset({tgt[a]}))
    return out
