"""The MILP formulations: conflict pairs, clique rows, warm starts, LPs."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.solvers import solve
from tasking_opt.solvers.heuristics.greedy import greedy_plan
from tasking_opt.solvers.milp.backends.highs import solve_highs
from tasking_opt.solvers.milp.formulations.build import build
from tasking_opt.solvers.milp.formulations.conflicts import conflict_pairs

from ...helpers import tiny_instance


def test_conflict_pairs_match_pairwise_check():
    inst = tiny_instance(8, 1)
    n = inst.num_collects
    got = {tuple(sorted(map(int, p))) for p in conflict_pairs(inst)}
    a, b = np.triu_indices(n, 1)
    bad = ~inst.may_follow(a, b) & ~inst.may_follow(b, a)
    bad &= inst.collects.target[a] != inst.collects.target[b]
    want = set(zip(a[bad].tolist(), b[bad].tolist(), strict=True))
    assert got == want


@pytest.mark.parametrize("formulation", ["strong", "pairwise", "clique", "flow"])
def test_warm_start_vector_satisfies_model(formulation):
    inst, _ = random_instance(60, horizon=4 * 3600.0, seed=2)
    b = build(inst, formulation, "scenario")
    v = b.warm_start(greedy_plan(inst))
    assert v is not None
    r = b.model.matrix() @ v
    assert (r >= b.model.row_lower - 1e-9).all()
    assert (r <= b.model.row_upper + 1e-9).all()
    assert set(np.unique(v[: b.ls.size])) <= {0.0, 1.0}


@pytest.mark.parametrize(("seed", "rate"), [(0, 1.0), (1, 1.0), (2, 0.1),
                                           (3, 0.05)])
def test_clique_rows_are_cliques_covering_every_conflict(seed, rate):
    # slow slews (0.05-0.1 deg/s) give non-monotone runs: pair rows remain
    inst, _ = random_instance(30, horizon=2 * 3600.0, seed=seed,
                              slew_rate=rate)
    b = build(inst, "clique", "expected")
    rows = next(r for r in b.model.rows if r.name == "clique")
    A = b.model.matrix()[rows.offset: rows.offset + rows.size]
    n = inst.num_collects
    a, c = np.triu_indices(n, 1)
    conflict = ~inst.may_follow(a, c) & ~inst.may_follow(c, a)
    same = inst.collects.target[a] == inst.collects.target[c]
    covered = np.zeros((n, n), dtype=bool)
    for r in range(A.shape[0]):
        cols = A.indices[A.indptr[r]: A.indptr[r + 1]]
        i, j = np.meshgrid(cols, cols, indexing="ij")
        off = i != j
        # a clique: every two of its collects conflict or share a target
        assert (~inst.may_follow(i[off], j[off])
                & ~inst.may_follow(j[off], i[off])
                | (inst.collects.target[i[off]]
                   == inst.collects.target[j[off]])).all()
        covered[i[off], j[off]] = True
    assert covered[a[conflict & ~same], c[conflict & ~same]].all()


def test_clique_lp_is_between_optimum_and_pairwise():
    inst, _ = random_instance(200, horizon=6 * 3600.0, seed=4)
    # the flow LP by IPM (dual simplex is much slower on it)
    lp = {f: solve_highs(build(inst, f, "expected").model, relax=True,
                         threads=1,
                         lp_solver="ipm" if f == "flow" else None).objective
          for f in ("pairwise", "clique", "flow")}
    opt = solve(inst, solver="milp", formulation="clique", gap=0.0,
                threads=1, time_limit=60).objective
    assert lp["pairwise"] >= lp["clique"] - 1e-6 >= opt - 1e-5
    assert lp["flow"] >= opt - 1e-5
    # and strictly tighter than the pair rows on this day
    assert lp["clique"] < lp["pairwise"] - 1e-3
