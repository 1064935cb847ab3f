"""The milp's warm start: best heuristic plan, polished."""

from __future__ import annotations

import pytest

from tasking_opt.evaluate import is_feasible
from tasking_opt.solvers import solve
from tasking_opt.solvers.base import collect_weights
from tasking_opt.solvers.heuristics.greedy import greedy_plan
from tasking_opt.solvers.heuristics.local_search import eject_and_insert

from ...helpers import TINY
from .days import dense_day


@pytest.mark.parametrize("kind", ["nominal", "expected"])
def test_milp_warm_start_is_polished(kind):
    from tasking_opt.evaluate import score
    from tasking_opt.solvers.base import objective_of
    from tasking_opt.solvers.heuristics.warm_start import heuristic_plan

    inst = dense_day(0)
    hp = heuristic_plan(inst, kind)
    assert is_feasible(hp, inst)
    value = objective_of(score(hp, inst), kind)
    for rule in ("earliest", "probability"):
        raw = objective_of(score(greedy_plan(inst, rule), inst), kind)
        assert value >= raw - 1e-9
    # polishing the warm start again finds nothing more
    w = collect_weights(inst, kind)
    again = eject_and_insert(inst, hp, w)
    assert w[again.collects].sum() == pytest.approx(w[hp.collects].sum())


def test_bad_polish_kicks_is_refused():
    from tasking_opt.exceptions import SolverError

    inst = TINY["rand4s0"]()
    with pytest.raises(SolverError, match="polish_kicks"):
        solve(inst, solver="milp", polish_kicks=-1)


def test_greedy_completion_from_nothing_is_the_probability_plan() -> None:
    from tasking_opt.engine.synthetic import random_instance
    from tasking_opt.solvers.heuristics.greedy import (
        greedy_completion,
        greedy_plan,
    )

    inst = random_instance(30, horizon=3600.0, seed=3)[0]
    full = greedy_plan(inst, "probability").collects
    assert greedy_completion(inst, []).collects.tolist() == full.tolist()
    # a prefix is kept and the rest follows the rule from its last collect
    part = greedy_completion(inst, full[:5]).collects
    assert part.tolist() == full.tolist()
    other = greedy_completion(inst, full[1:2]).collects
    assert other[0] == full[1] and len(other) > 1
