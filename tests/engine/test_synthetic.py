"""Synthetic instances: pinned contents, independent scenario streams."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.synthetic import chain_instance, random_instance

# fingerprints of instances that tests elsewhere rely on: a change here
# changes every synthetic test day
PINNED = [
    (dict(num_targets=25, seed=1),
     "3ea132349103244a845b6acb92526c5c75ebd2bacd670e6c374141be3eae9caa"),
    (dict(num_targets=60, seed=1),
     "10bcd621bf256807130f90e7bb2733527af5222a160cf4723b48049defd6abe3"),
    (dict(num_targets=8, horizon=900, seed=2, window_duration=(30, 80),
          timing_sigma=(5, 30), collect_step=15.0),
     "95fd90ee72f4bb5b9f208726ea8d063f33ff383f3b8a11fc1037be45a8bac639"),
]


@pytest.mark.parametrize(("kw", "fingerprint"), PINNED)
def test_random_instance_is_pinned(kw, fingerprint):
    inst, ev = random_instance(**kw)
    assert inst.fingerprint == fingerprint
    ev.check_matches(inst)


def test_chain_instance_is_pinned():
    assert chain_instance(3).fingerprint == (
        "3f0de01ca1818c81faef6a0edbf552d131ee9a2959259a9a61713487f53c05b1")


def test_scenario_counts_change_neither_the_day_nor_the_other_stream():
    """Planning and evaluation scenarios come from their own streams: the
    number of planning scenarios changes neither the windows and collects
    nor the evaluation scenarios."""
    a, ea = random_instance(30, seed=4, num_scenarios=5, num_evaluation=7)
    b, eb = random_instance(30, seed=4, num_scenarios=9, num_evaluation=7)
    assert np.array_equal(a.collects.start, b.collects.start)
    assert np.array_equal(a.collects.los_end, b.collects.los_end)
    assert (a.feasible.shape[1], b.feasible.shape[1]) == (5, 9)
    assert np.array_equal(ea.feasible, eb.feasible)
