"""The graph solver: options and the memory check."""

from __future__ import annotations

import pytest

from tasking_opt.engine.synthetic import chain_instance
from tasking_opt.evaluate import is_feasible
from tasking_opt.exceptions import SolverError
from tasking_opt.solvers import solve


@pytest.mark.parametrize(
    ("opts", "msg"),
    [
        ({"weights": "scenario"}, "weights"),
        ({"method": "dijkstra"}, "method"),
        ({"iterations": 0}, "iterations"),
        ({"step": 3.0}, "step"),
        ({"backend": "igraph"}, "backend"),
        ({"relaxation": "ng-route"}, "relaxation"),
        ({"backend": "networkx", "relaxation": "no-return"},
         "relaxation 'no-return' needs backend 'dp'"),
    ],
)
def test_bad_options_are_refused(opts: dict, msg: str) -> None:
    with pytest.raises(SolverError, match=msg):
        solve(chain_instance(3), "graph", **opts)


def test_refuses_a_day_whose_lists_do_not_fit(random8):
    """A day too big for the DP's lists gets one clear error, not an
    out-of-memory kill part way."""
    from tasking_opt.solvers.graph import check_memory

    inst, _ = random8
    with pytest.raises(SolverError, match=r"graph: the longest-path DP .* "
                       r"more than the 0\.0 GB available"):
        check_memory(inst, "no-return", 1000)
    check_memory(inst, "no-return", None)  # unknown memory: no check
    check_memory(inst, "no-return", 1e12)
    res = solve(inst, solver="graph")
    assert is_feasible(res.plan, inst) and len(res.plan) > 0
