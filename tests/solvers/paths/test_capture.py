"""The capture model's Lagrangian bound: above every plan with backups,
at the optimum where no backup can help, and tighter than the
everything-captured caps inside milp's component split."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.solvers import solve
from tasking_opt.solvers.base import collect_weights
from tasking_opt.solvers.milp.methods import components, robust
from tasking_opt.solvers.paths.capture import capture_dual

from ...helpers import instance
from ..test_all_solvers import brute_force_optimum
from .oracles import brute_force, single_collect_instance


@pytest.mark.parametrize("name", ["one_target_two_windows",
                                  "tiny_random_1"])
@pytest.mark.parametrize("m", [1, 2, 3])
def test_the_bound_holds_above_every_plan_with_backups(name, m):
    inst = instance(name)
    best = brute_force_optimum(inst, "scenario", m)
    dual = capture_dual(inst, iterations=500)
    assert dual.iterations > 0
    assert dual.bound >= best - 1e-9
    # aimed at the optimum it stops no lower
    aimed = capture_dual(inst, lower=best, iterations=500)
    assert aimed.bound >= best - 1e-9


@pytest.mark.parametrize("seed", range(3))
def test_the_bound_is_the_optimum_where_backups_cannot_help(seed):
    # one collect per target: a plan is worth its collects' expected
    # rewards, and the first multipliers give the longest such path
    inst = single_collect_instance(seed)
    w = collect_weights(inst, "expected")
    dual = capture_dual(inst, iterations=50)
    assert dual.bound == pytest.approx(brute_force(inst, w), abs=1e-9)
    assert capture_dual(inst, np.zeros(0, dtype=np.int64)).bound == 0.0


def test_components_too_big_for_a_root_get_the_dual_not_the_cap(
        monkeypatch):
    # every component's root is made to look too slow for the time: the
    # capture dual bounds them; the sum stays above the proven optimum
    # and below the everything-captured caps' sum
    inst = random_instance(120, horizon=6 * 3600.0, seed=4)[0]
    kw = {"solver": "milp", "objective": "scenario", "threads": 1,
          "max_collects_per_target": 2}
    best = solve(inst, components=False, **kw)
    assert best.termination.value == "optimal"
    monkeypatch.setattr(robust, "_ROOT_S", 1e3)
    monkeypatch.setattr(components, "DUAL_SHARE", 0.0)
    capped = solve(inst, time_limit=6.0, **kw)
    monkeypatch.setattr(components, "DUAL_SHARE", 0.5)
    res = solve(inst, time_limit=6.0, **kw)
    rows = res.details["dual_bounds"]
    assert rows and any(r["bound"] < r["cap"] - 1e-6 for r in rows)
    assert res.bound >= best.objective - 1e-6
    assert res.bound >= res.objective - 1e-9
    assert res.bound < capped.bound - 1e-6
