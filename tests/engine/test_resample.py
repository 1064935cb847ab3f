"""New planning scenarios for an existing instance: same collects, same
evaluation set, the planning stream of the chosen ensemble."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.generate import generate
from tasking_opt.engine.resample import planning_ensemble, with_planning
from tasking_opt.engine.scenario import default_scenario_path, load_scenario
from tasking_opt.exceptions import InvalidInstanceError

SMALL = {"horizon": 1800.0, "planning_scenarios": 3,
         "evaluation_scenarios": 2,
         "targets": {"source": "random", "count": 150}}


@pytest.fixture(scope="module")
def days():
    s = load_scenario(default_scenario_path(), **SMALL)
    kw = {"progress": False, "workers": 1}
    return s, generate(s, **kw), generate(s, linear=True, **kw)


def test_planning_ensemble_is_the_generators_linear_block(days):
    s, (inst, ev), (lin, _) = days
    feas = planning_ensemble(inst, s, progress=False)
    assert feas.shape == (inst.num_collects, 3)
    # the same draws of the planning stream as a linear instance's
    assert np.array_equal(feas, lin.feasible)


def test_with_planning_keeps_collects_and_evaluation(days):
    s, (inst, ev), _ = days
    more = planning_ensemble(inst, s.replace(planning_scenarios=7),
                             progress=False)
    new, new_ev = with_planning(inst, ev, more, "k7")
    assert new.num_scenarios == 7 and new.collects == inst.collects
    # the fingerprint is that of the collects: plans carry over
    assert new.fingerprint == inst.fingerprint
    new_ev.check_matches(new)
    assert np.array_equal(new_ev.feasible, ev.feasible)
    assert new.meta.name.endswith("-k7")
    assert new.meta.scenario["planning_scenarios"] == 7
    assert new.meta.scenario["ensemble"] == \
        "linear planning, nonlinear evaluation"
    # nested streams: the first three draws are the K = 3 ones
    assert np.array_equal(more[:, :3], planning_ensemble(inst, s,
                                                         progress=False))


def test_with_planning_refuses_a_wrong_shape(days):
    _, (inst, ev), _ = days
    with pytest.raises(InvalidInstanceError, match="rows"):
        with_planning(inst, ev, np.ones((3, 2), bool), "k2")
