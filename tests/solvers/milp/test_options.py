"""The option table and the typed option objects built from it."""

from __future__ import annotations

import dataclasses
import math

import pytest

from tasking_opt.exceptions import SolverError
from tasking_opt.solvers import get_solver, make_params
from tasking_opt.solvers.milp.options import (
    AUTO_DIRECT_MAX,
    DIRECT_MAX_COLLECTS,
    FIX_AUTO_MAX,
    FixingOptions,
    HighsSettings,
    LnsOptions,
    MilpOptions,
    auto_method,
)

#: the option table of ``milp`` (name -> default): -O key=value, the
#: solvers listing and models/solvers/*.toml depend on it
TABLE = {
    "formulation": "clique", "objective": "expected", "presolve": "auto",
    "frontend": "", "engine": "auto", "method": "auto", "export": "",
    "risk_rounds": "on",
    "components": True,
    "warm_start": True, "polish_kicks": 200, "block": 5700.0,
    "lns_formulation": "", "lns_collects": 600, "lns_time": 0.0,
    "overlap": 600.0, "bound": "lagrangian", "fix_iterations": 200,
    "fix_multipliers": "subgradient", "fix_level_collects": 8000,
    "fix_collects": 30000,
    "max_collects_per_target": 1, "cvar_alpha": 0.1, "risk_weight": 1.0,
}


def test_option_table_is_unchanged():
    table = get_solver("milp").options
    assert list(table) == list(TABLE)
    assert {k: o.default for k, o in table.items()} == TABLE
    assert get_solver("milp-fixing").options["method"].default == (
        "lagrangian-fixing")
    assert list(get_solver("milp-cvxpy").options) == list(TABLE)


def test_defaults_resolve_to_concrete_settings():
    params = make_params("milp", time_limit=30.0, seed=3, threads=1,
                         gap=0.01)
    o = MilpOptions.from_params(params, "highs", 100)
    assert (o.method, o.frontend, o.formulation) == ("direct", "highs",
                                                     "clique")
    assert o.highs == HighsSettings(gap=0.01, threads=1, seed=3,
                                    verbose=False, presolve="auto")
    assert o.lns == LnsOptions("flow", collects=600, time=10.0,
                               block=5700.0, overlap=600.0)
    assert o.fixing == FixingOptions(200, "subgradient", 8000, 30000)
    assert o.time_limit == 30.0
    assert math.isinf(MilpOptions.from_params(make_params("milp")).time_limit)
    cv = MilpOptions.from_params(make_params("milp-cvxpy"), "cvxpy", 100)
    assert cv.frontend == "cvxpy"


def test_options_are_frozen():
    o = MilpOptions()
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.method = "lns"  # type: ignore[misc]
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.lns.collects = 5  # type: ignore[misc]


@pytest.mark.parametrize("frontend, n, method", [
    ("highs", AUTO_DIRECT_MAX, "direct"),
    ("highs", AUTO_DIRECT_MAX + 1, "lagrangian-fixing"),
    ("highs", FIX_AUTO_MAX, "lagrangian-fixing"),
    ("highs", FIX_AUTO_MAX + 1, "lns"),
    ("pyomo", DIRECT_MAX_COLLECTS, "direct"),
    ("cvxpy", DIRECT_MAX_COLLECTS + 1, "direct"),
])
def test_auto_method_by_size(frontend, n, method):
    assert auto_method(frontend, n) == method
    params = make_params("milp", frontend=frontend)
    if method == "direct" or frontend == "highs":
        assert MilpOptions.from_params(params, "highs", n).method == method
    else:
        # only highs runs the decompositions
        with pytest.raises(SolverError, match="needs frontend"):
            MilpOptions.from_params(params, "highs", n)


@pytest.mark.parametrize("method, formulation, lns_form, time", [
    ("lns", "clique", "flow", 10.0),
    ("rolling", "pairwise", "flow", 10.0),
    ("lagrangian-fixing", "clique", "clique", 2.0),
    ("lagrangian-fixing", "strong", "clique", 2.0),
    ("lagrangian-fixing", "pairwise", "pairwise", 2.0),
    ("lagrangian-fixing", "flow", "pairwise", 2.0),
])
def test_lns_window_defaults_follow_the_method(method, formulation,
                                               lns_form, time):
    params = make_params("milp", method=method, formulation=formulation)
    lo = MilpOptions.from_params(params, "highs", 10).lns
    assert (lo.formulation, lo.time) == (lns_form, time)


def test_lns_options_given_win_over_the_defaults():
    params = make_params("milp", method="lagrangian-fixing",
                         lns_formulation="flow", lns_collects=150,
                         lns_time=0.5, block=1200.0, overlap=60.0)
    lo = MilpOptions.from_params(params, "highs", 10).lns
    assert lo == LnsOptions("flow", collects=150, time=0.5, block=1200.0,
                            overlap=60.0)
    # lns_time 0 stands for the window model's default
    zero = make_params("milp", method="lns", lns_formulation="clique")
    assert MilpOptions.from_params(zero, "highs", 10).lns.time == 2.0


def test_option_objects_check_their_values():
    with pytest.raises(SolverError, match="collects"):
        LnsOptions(collects=0)
    with pytest.raises(SolverError, match="time"):
        LnsOptions(time=-1.0)
    with pytest.raises(SolverError, match="presolve"):
        HighsSettings(presolve="maybe")
    with pytest.raises(SolverError, match="method"):
        MilpOptions(method="auto")
    with pytest.raises(SolverError, match="needs frontend"):
        MilpOptions(method="lns", frontend="pyomo")


def test_highs_settings_are_the_solve_highs_keywords():
    import inspect

    from tasking_opt.solvers.milp.backends.highs import solve_highs

    kw = HighsSettings(gap=0.0, threads=2, seed=5, presolve="off").kwargs()
    assert kw == {"gap": 0.0, "threads": 2, "seed": 5, "verbose": False,
                  "presolve": "off"}
    assert set(kw) <= set(inspect.signature(solve_highs).parameters)


def test_window_engine_follows_the_method():
    fix = MilpOptions.from_params(make_params("milp-fixing"), "highs", 1000)
    assert (fix.engine, fix.window_engine) == ("auto", "cpsat")
    lns = MilpOptions.from_params(make_params("milp", method="lns"),
                                  "highs", 1000)
    assert (lns.window_engine, lns.lns.formulation) == ("highs", "flow")
    cp = MilpOptions.from_params(
        make_params("milp", method="lns", engine="cpsat"), "highs", 1000)
    assert (cp.window_engine, cp.lns.formulation) == ("cpsat", "clique")
    hi = MilpOptions.from_params(make_params("milp-fixing", engine="highs"),
                                 "highs", 1000)
    assert hi.window_engine == "highs"
    with pytest.raises(SolverError, match="window engine"):
        dataclasses.replace(fix, window_engine="auto")
