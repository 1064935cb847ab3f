"""Common solver options (time_limit, seed, threads, gap, verbose): converted
and checked once, like a solver's own, from every source (Python values,
strings from ``-O`` and ``compare`` specs, TOML values)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from tasking_opt.cli import main
from tasking_opt.exceptions import SolverError
from tasking_opt.solvers import SolveParams, make_params, solve

from ..helpers import DATA, read


def test_common_options_given_as_strings_are_converted():
    p = make_params("greedy", time_limit="5", seed="3", threads="1",
                    gap="0.01", verbose="true")
    assert (p.time_limit, p.seed, p.threads, p.gap, p.verbose) == \
        (5.0, 3, 1, 0.01, True)
    assert type(p.seed) is int and type(p.gap) is float


def test_common_options_as_strings_give_the_same_result_as_numbers():
    inst = read("random8.npz")
    as_text = solve(inst, solver="mdp", seed="3", gap="0.01", threads="1")
    as_numbers = solve(inst, solver="mdp", seed=3, gap=0.01, threads=1)
    assert list(as_text.plan.collects) == list(as_numbers.plan.collects)
    assert as_text.plan.settings == as_numbers.plan.settings


def test_toml_values_of_common_options_are_converted():
    # TOML gives an int for "5" and a float for "3.0"; both are exact
    p = make_params("greedy", time_limit=5, seed=3.0, gap=0)
    assert (p.time_limit, p.seed, p.gap) == (5.0, 3, 0.0)
    assert type(p.seed) is int and type(p.time_limit) is float


@pytest.mark.parametrize(("key", "value", "rule"), [
    ("gap", "2", "must be in [0, 1); got '2'"),
    ("gap", "abc", "must be float, got 'abc'"),
    ("gap", "nan", "is NaN"),
    ("seed", "-1", "must be >= 0; got '-1'"),
    ("seed", "1.5", "must be int, got '1.5'"),
    ("seed", 1.5, "must be int, got 1.5"),
    ("seed", True, "must be int, got True"),
    ("threads", "0", "must be >= 1; got '0'"),
    ("time_limit", "0", "must be > 0 s; got '0'"),
    ("time_limit", "soon", "must be float, got 'soon'"),
    ("verbose", "maybe", "must be bool, got 'maybe'"),
])
def test_bad_common_option_is_refused_like_a_solver_option(key, value, rule):
    with pytest.raises(SolverError) as err:
        make_params("greedy", **{key: value})
    assert str(err.value) == f"option {key!r} of solver 'greedy' {rule}"


def test_negative_seed_is_refused_before_a_backend_sees_it():
    # numpy's generators raised a bare ValueError deep inside mcts and milp
    with pytest.raises(SolverError, match="'seed' of solver 'mcts'"):
        solve(read("random8.npz"), solver="mcts", seed=-1)


def test_solve_params_built_directly_convert_and_check_alike():
    assert SolveParams(gap="0.01", seed="2").gap == 0.01
    assert math.isinf(SolveParams().time_limit)
    assert SolveParams().threads is None
    with pytest.raises(SolverError, match=r"^option 'gap' must be in"):
        SolveParams(gap=2)


def test_dash_o_gap_seed_threads_are_accepted_by_solve(tmp_path: Path,
                                                       capsys):
    out = tmp_path / "plan.json"
    code = main(["solve", str(DATA / "random8.npz"), "--solver", "greedy",
                 "-O", "gap=0.01", "-O", "seed=3", "-O", "threads=1",
                 "-O", "time-limit=5", "-o", str(out)])
    assert code == 0, capsys.readouterr().err
    settings = json.loads(out.read_text())["settings"]
    assert (settings["gap"], settings["seed"], settings["threads"],
            settings["time_limit"]) == (0.01, 3, 1, 5.0)


def test_config_file_common_options_as_strings_are_accepted(tmp_path: Path,
                                                            capsys):
    cfg = tmp_path / "s.toml"
    cfg.write_text('solver = "greedy"\ngap = "0.01"\nseed = "3"\n'
                   'threads = 1\ntime_limit = 5\n')
    out = tmp_path / "plan.json"
    code = main(["solve", str(DATA / "random8.npz"), "--config", str(cfg),
                 "-o", str(out)])
    assert code == 0, capsys.readouterr().err
    settings = json.loads(out.read_text())["settings"]
    assert (settings["gap"], settings["seed"], settings["time_limit"]) == \
        (0.01, 3, 5.0)


def test_bad_dash_o_gap_gets_one_error_line(tmp_path: Path, capsys):
    out = tmp_path / "plan.json"
    code = main(["solve", str(DATA / "random8.npz"), "--solver", "greedy",
                 "-O", "gap=1.5", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 1
    assert err == ("error: option 'gap' of solver 'greedy' must be in "
                   "[0, 1); got '1.5'\n")
    assert not out.exists()
