"""Fixtures of the milp tests: tiny days with their brute-force optima."""

from __future__ import annotations

import pytest

from tasking_opt.solvers.base import collect_weights

from ...helpers import TINY
from ..paths.oracles import brute_force


@pytest.fixture(scope="module", params=sorted(TINY))
def tiny(request):
    """A tiny instance and its optimum for the nominal and expected
    weights (the scenario objective has the expected ones)."""
    inst = TINY[request.param]()
    opt = {
        kind: brute_force(inst, collect_weights(inst, kind))
        for kind in ("nominal", "expected")
    }
    return inst, opt
