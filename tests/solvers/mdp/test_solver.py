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


def test_mdp_cut_by_its_limit_is_never_below_greedy() -> None:
    """A cut mdp run takes its steps at depth 1 within its look-ahead,
    which on this day lands below the greedy plan; it returns that."""
    from tasking_opt.engine.synthetic import random_instance
    from tasking_opt.solvers.base import collect_weights
    from tasking_opt.solvers.heuristics.greedy import greedy_plan

    inst = random_instance(40, horizon=7200.0, seed=4)[0]
    res = solve(inst, "mdp", horizon=90.0, time_limit=1e-9)
    w = collect_weights(inst, "expected")
    greedy = float(w[greedy_plan(inst, "probability").collects].sum())
    depth1 = solve(inst, "mdp", depth=1, horizon=90.0)
    assert depth1.objective < greedy  # the day shows the defect
    assert res.termination.value == "time_limit"
    assert res.details["greedy_floor"] is True
    assert res.objective == pytest.approx(greedy)
