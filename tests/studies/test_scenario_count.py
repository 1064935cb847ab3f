"""The scenario-count study: CVaR, nested scenario cuts, the K x planner
grid on one evaluation set, resuming, generation and its cache."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.generate import generate
from tasking_opt.engine.scenario import default_scenario_path, load_scenario
from tasking_opt.engine.synthetic import random_instance
from tasking_opt.evaluate import realised_rewards, score
from tasking_opt.exceptions import InvalidInstanceError
from tasking_opt.solvers import solve
from tasking_opt.studies.scenario_count import (
    COLUMNS,
    Planner,
    cvar,
    scenario_count_figure,
    scenario_count_rows,
    scenario_count_study,
    scenario_subset,
)

GREEDY = Planner("greedy", "greedy")
MILP = Planner("milp expected", "milp", {"objective": "expected"})


@pytest.fixture(scope="module")
def day():
    return random_instance(25, horizon=3600, seed=2, num_scenarios=20,
                           num_evaluation=50, timing_sigma=(10, 40))


def test_cvar_by_hand():
    assert cvar(range(1, 11), 0.2) == pytest.approx(1.5)
    assert cvar([5.0, 1.0, 3.0], 1.0) == pytest.approx(3.0)
    # 0.75 of two outcomes: all of the worst, half of the next
    assert cvar([10.0, 0.0], 0.75) == pytest.approx(5.0 / 1.5)
    assert cvar([4.0] * 7, 0.1) == pytest.approx(4.0)
    with pytest.raises(ValueError):
        cvar([1.0], 0.0)
    with pytest.raises(ValueError):
        cvar([], 0.1)


def test_subset_keeps_the_first_k_scenarios(day):
    inst, _ = day
    sub = scenario_subset(inst, 7)
    assert np.array_equal(sub.feasible, inst.feasible[:, :7])
    assert sub.fingerprint == inst.fingerprint
    assert sub.meta.scenario["planning_scenarios"] == 7
    assert sub.meta.scenario["planning_scenarios_of"] == 20
    assert scenario_subset(inst, 20) is inst
    with pytest.raises(InvalidInstanceError):
        scenario_subset(inst, 21)


def test_engine_planning_scenarios_are_nested():
    # the study's premise: the first K of a K' > K run are the K run's
    s = load_scenario(default_scenario_path(), horizon=1800.0,
                      planning_scenarios=2, evaluation_scenarios=2,
                      targets={"source": "random", "count": 120})
    small, small_ev = generate(s, linear=True, progress=False)
    big, big_ev = generate(s.replace(planning_scenarios=5), linear=True,
                           progress=False)
    assert np.array_equal(big.feasible[:, :2], small.feasible)
    assert np.array_equal(big_ev.feasible, small_ev.feasible)
    assert (big.feasible[:, 2:] != big.feasible[:, :1]).any()


def test_rows_score_each_plan_on_the_one_evaluation_set(day):
    inst, ev = day
    seen = []
    rows = scenario_count_rows(inst, ev, [20, 5], [GREEDY, MILP],
                               time_limit=2, on_row=seen.append)
    assert [(r["k"], r["label"]) for r in rows] == [
        (5, "greedy"), (5, "milp expected"), (20, "greedy"),
        (20, "milp expected")]
    assert seen == rows and all(set(r) == set(COLUMNS) for r in rows)
    assert {r["num_evaluation"] for r in rows} == {50}
    # the K=5 greedy row is the plan of the 5-scenario cut, scored alike
    sub = scenario_subset(inst, 5)
    res = solve(sub, solver="greedy", time_limit=5, seed=0, threads=1)
    s = score(res.plan, sub, ev)
    r = rows[0]
    assert r["planning_mean"] == pytest.approx(s.planning_mean)
    assert r["planning_cvar"] == pytest.approx(
        cvar(realised_rewards(res.plan, sub), 0.1))
    assert r["realised_mean"] == pytest.approx(s.realised_mean)
    assert r["realised_cvar"] == pytest.approx(
        cvar(realised_rewards(res.plan, inst, ev.feasible), 0.1))
    assert r["realised_cvar"] < r["realised_mean"]
    assert rows[1]["status"] in ("optimal", "feasible")


def test_finished_rows_are_kept_not_rerun(day):
    inst, ev = day
    fake = {c: "" for c in COLUMNS}
    fake.update(k="5", label="greedy", settings=GREEDY.settings,
                realised_mean="-1")
    seen = []
    rows = scenario_count_rows(inst, ev, [5], [GREEDY], done=[fake],
                               on_row=seen.append)
    assert rows[0]["realised_mean"] == "-1" and seen == []


def test_bad_k_raises(day):
    inst, ev = day
    with pytest.raises(InvalidInstanceError, match="K must lie"):
        scenario_count_rows(inst, ev, [5, 50], [GREEDY])
    _, other_ev = random_instance(10, horizon=3600, seed=9)
    with pytest.raises(InvalidInstanceError, match="another instance"):
        scenario_count_rows(inst, other_ev, [5], [GREEDY])


def test_study_generates_once_and_reuses_its_cache(tmp_path):
    said = []
    kw = dict(overrides={"horizon": 1800.0, "evaluation_scenarios": 3,
                         "targets": {"source": "random", "count": 1}},
              cache=tmp_path / "inst", progress=False, workers=1,
              say=said.append, time_limit=5)
    rows = scenario_count_study(default_scenario_path(), None, 60, [1, 3],
                                [GREEDY], 0, **kw)
    assert [r["k"] for r in rows] == [1, 3]
    assert (tmp_path / "inst.npz").is_file()
    assert any(s.startswith("generating") for s in said)
    said.clear()
    again = scenario_count_study(default_scenario_path(), None, 60, [1, 3],
                                 [GREEDY], 0, **kw)
    assert any(s.startswith("reusing") for s in said)
    assert [r["realised_mean"] for r in again] == \
        [r["realised_mean"] for r in rows]


def test_figure_writes_a_png(tmp_path, day):
    rows = [{"k": k, "label": lab, "realised_mean": m, "planning_mean": m + 1,
             "realised_cvar": m - 2}
            for k, m in ((10, 5.0), (30, 6.0)) for lab in ("a", "b")]
    path = scenario_count_figure(rows, tmp_path / "x" / "f.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
