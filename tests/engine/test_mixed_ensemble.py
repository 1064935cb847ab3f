"""generate(linear=True, evaluation_linear=False): linearised planning
scenarios, fully propagated evaluation scenarios."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.generate import generate
from tasking_opt.engine.scenario import default_scenario_path, load_scenario

SMALL = {"horizon": 1800.0, "planning_scenarios": 3,
         "evaluation_scenarios": 2,
         "targets": {"source": "random", "count": 150}}


@pytest.fixture(scope="module")
def three():
    s = load_scenario(default_scenario_path(), **SMALL)
    kw = {"progress": False, "workers": 1}
    return (generate(s, **kw), generate(s, linear=True, **kw),
            generate(s, linear=True, evaluation_linear=False, **kw))


def test_mixed_takes_each_block_from_its_own_ensemble(three):
    (nl, nl_ev), (li, _), (mx, mx_ev) = three
    assert mx.collects == nl.collects == li.collects  # one nominal
    assert np.array_equal(mx.feasible, li.feasible)
    assert np.array_equal(mx_ev.feasible, nl_ev.feasible)
    assert mx_ev.instance_fingerprint == nl_ev.instance_fingerprint


def test_mixed_metadata_names_both_ensembles(three):
    (nl, _), (li, _), (mx, _) = three
    assert nl.meta.scenario["ensemble"] == "nonlinear"
    assert li.meta.scenario["ensemble"] == "linear"
    assert mx.meta.scenario["ensemble"] == \
        "linear planning, nonlinear evaluation"


def test_nonlinear_planning_linear_evaluation_also_works(three):
    (nl, _), (_, li_ev), _ = three
    s = load_scenario(default_scenario_path(), **SMALL)
    inst, ev = generate(s, linear=False, evaluation_linear=True,
                        progress=False, workers=1)
    assert np.array_equal(inst.feasible, nl.feasible)
    assert np.array_equal(ev.feasible, li_ev.feasible)
    assert inst.meta.scenario["ensemble"] == \
        "nonlinear planning, linear evaluation"
