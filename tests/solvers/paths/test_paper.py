"""The paper's label-matrix longest path."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.evaluate import is_feasible
from tasking_opt.exceptions import SolverError
from tasking_opt.plan import Plan
from tasking_opt.solvers import solve
from tasking_opt.solvers.graph import (
    collect_weights,
    paper_longest_path,
)

from .oracles import brute_force, paper_rule, repeat_instance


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


@pytest.mark.parametrize("seed", range(3))
def test_paper_method_equals_the_pairwise_rule(seed: int) -> None:
    inst, _ = random_instance(12, horizon=1800.0, seed=seed)
    # continuous weights: no ties, so both must pick the same labels
    w = np.random.default_rng(seed).uniform(0.5, 1.5, inst.num_collects)
    assert paper_longest_path(inst, w)[0] == pytest.approx(
        paper_rule(inst, w))


def test_paper_refuses_instances_over_its_memory_limit() -> None:
    inst, _ = random_instance(30, horizon=3600.0, seed=0)
    with pytest.raises(SolverError, match="lagrangian"):
        solve(inst, "graph", method="paper", max_memory=10.0)
