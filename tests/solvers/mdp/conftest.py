"""Small days for the MDP solvers."""

from __future__ import annotations

import pytest

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.instance import Instance


@pytest.fixture(scope="module")
def small() -> Instance:
    """40 targets over 2 h: several passes, overlapping windows."""
    return random_instance(40, horizon=7200.0, seed=4)[0]


@pytest.fixture(scope="module")
def tiny() -> Instance:
    """6 targets over 15 min: small enough for a plain recursion."""
    return random_instance(6, horizon=900.0, seed=2,
                           window_duration=(20.0, 50.0))[0]


@pytest.fixture(scope="module")
def revisits() -> Instance:
    """3 targets with several passes in 10 min: a target collected inside
    the search tree comes back within the look-ahead."""
    return random_instance(3, horizon=600.0, seed=5, windows_per_target=4.0,
                           window_duration=(12.0, 30.0))[0]
