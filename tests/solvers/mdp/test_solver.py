"""The mdp and mcts solvers: options."""

from __future__ import annotations

import pytest

from tasking_opt.engine.synthetic import chain_instance
from tasking_opt.exceptions import SolverError
from tasking_opt.solvers import solve


@pytest.mark.parametrize(
    ("solver", "opts", "msg"),
    [
        ("mdp", {"depth": 0}, "depth"),
        ("mdp", {"depth": 5}, "depth"),
        ("mdp", {"horizon": -1.0}, "horizon"),
        ("mdp", {"discount": 0.0}, "discount"),
        ("mdp", {"discount": 1.5}, "discount"),
        ("mdp", {"breadth": -1}, "breadth"),
        ("mcts", {"iterations": 0}, "iterations"),
        ("mcts", {"exploration": -1.0}, "exploration"),
        ("mcts", {"rollout": "smart"}, "rollout"),
        ("mcts", {"horizon": float("inf")}, "horizon"),
    ],
)
def test_bad_options_are_refused(solver: str, opts: dict, msg: str) -> None:
    with pytest.raises(SolverError, match=msg):
        solve(chain_instance(3), solver, **opts)
