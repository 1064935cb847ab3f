"""Path values of a whole day and of a subset agree."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.solvers.paths.values import PathValues


@pytest.mark.parametrize("seed", range(3))
def test_whole_day_filter_equals_the_local_structure(seed: int) -> None:
    # the compiled own-target filter (whole day) and the numpy local
    # structure over every collect must keep exactly the same entries
    inst = random_instance(40, horizon=4 * 3600.0, seed=seed,
                           slew_rate=0.3 + 0.4 * seed)[0]
    lean = PathValues(inst).chains
    ref = PathValues(inst, np.arange(inst.num_collects)).chains
    assert np.asarray(lean.first).size < inst.transitions.num_entries
    for name in ("order", "far", "ptr", "first", "same_next"):
        np.testing.assert_array_equal(
            np.asarray(getattr(lean, name)), np.asarray(getattr(ref, name)),
            err_msg=name)
