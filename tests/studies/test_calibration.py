"""Calibration of p: reliability table, Brier score and its
decomposition, against hand computations."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.exceptions import InvalidInstanceError
from tasking_opt.instance import EvaluationSet
from tasking_opt.studies.calibration import (
    bin_edges,
    brier_by_scenario,
    brier_difference,
    brier_score,
    calibration,
    compare_p,
    reliability,
    reliability_figure,
    wilson_interval,
)


def test_bins_are_centred_on_the_multiples_of_the_width():
    e = bin_edges(10)
    assert e.size == 12
    assert e[0] == pytest.approx(-0.05) and e[-1] == pytest.approx(1.05)
    # p = j / 10 from ten scenarios: a bin each
    p = np.arange(11) / 10
    r = reliability(p, np.ones((11, 1), bool), bins=10)
    assert r.collects.tolist() == [1] * 11
    # explicit edges at the p values: linspace's 0.30000000000000004 is
    # above 3/10, and 3/10 still belongs to the bin starting there
    r = reliability(p[:10], np.ones((10, 1), bool),
                    bins=np.linspace(0, 1, 11))
    assert r.collects.tolist() == [1] * 10
    with pytest.raises(ValueError):
        bin_edges([0.5, 0.2])


def test_reliability_by_hand():
    p = [0.0, 0.5, 0.5, 1.0]
    f = np.array([[0, 1, 0], [1, 0, 1], [1, 1, 0], [1, 1, 1]], bool)
    r = reliability(p, f, bins=2)  # bins centred on 0, 0.5, 1
    assert r.collects.tolist() == [1, 2, 1]
    assert r.cells.tolist() == [3, 6, 3]
    assert r.feasible.tolist() == [1, 4, 3]
    assert r.mean_p.tolist() == [0.0, 0.5, 1.0]
    assert r.observed == pytest.approx([1 / 3, 2 / 3, 1.0])
    # middle bin: per-scenario shares 1, 1/2, 1/2 -> sd sqrt(1/12)
    se = np.sqrt(1 / 12) / np.sqrt(3)
    assert r.scenario_low[1] == pytest.approx(2 / 3 - 1.959964 * se)
    assert r.scenario_high[1] == pytest.approx(min(1, 2 / 3 + 1.959964 * se))
    lo, hi = wilson_interval(4, 6)
    assert (r.wilson_low[1], r.wilson_high[1]) == (lo, hi)
    rows = r.rows()
    assert [x["collects"] for x in rows] == [1, 2, 1]
    assert rows[0]["bin_low"] == 0.0 and rows[-1]["bin_high"] == 1.0


def test_wilson_interval_matches_the_formula():
    lo, hi = wilson_interval(5, 10)
    assert (float(lo), float(hi)) == pytest.approx((0.2366, 0.7634),
                                                   abs=1e-4)
    lo, hi = wilson_interval(0, 20)
    assert float(lo) == pytest.approx(0.0, abs=1e-12)
    assert float(hi) == pytest.approx(0.1611, abs=1e-4)


def test_brier_by_hand():
    b = brier_score([0.5, 1.0], [[1, 0], [1, 1]])
    # cells: (0.5-1)^2, (0.5-0)^2, 0, 0
    assert b.score == pytest.approx(0.125)
    assert b.base_rate == pytest.approx(0.75)
    assert b.reliability == pytest.approx(0.0)
    assert b.resolution == pytest.approx(0.5 * 0.25**2 * 2)
    assert b.uncertainty == pytest.approx(0.1875)
    assert b.within_bin == pytest.approx(0.0, abs=1e-15)
    assert b.cells == 4


def test_brier_decomposition_adds_up_with_spread_inside_bins():
    rng = np.random.default_rng(1)
    p = rng.uniform(0, 1, 500)
    f = rng.uniform(size=(500, 40)) < p[:, None] ** 2  # miscalibrated
    b = brier_score(p, f, bins=5)
    direct = np.mean((p[:, None] - f) ** 2)
    assert b.score == pytest.approx(direct)
    assert b.score == pytest.approx(b.reliability - b.resolution +
                                    b.uncertainty + b.within_bin)
    assert b.reliability > 0.01  # p^2 against p is visible
    assert abs(b.within_bin) > 1e-6


def test_evaluating_on_the_planning_scenarios_is_perfectly_reliable():
    inst, _ = random_instance(30, horizon=3600, seed=3, num_scenarios=10,
                              timing_sigma=(10, 40))
    ev = EvaluationSet(inst.fingerprint, inst.feasible, inst.meta)
    c = calibration(inst, ev)
    assert c.brier.reliability == pytest.approx(0.0, abs=1e-15)
    assert c.brier.score == pytest.approx(np.mean(inst.p * (1 - inst.p)))
    assert c.num_planning == c.num_evaluation == 10
    assert (inst.p < 1).any()  # the test means something


def test_calibration_of_another_p_and_a_wrong_evaluation_set():
    inst, ev = random_instance(20, horizon=3600, seed=0, num_evaluation=30)
    other = np.clip(inst.p - 0.3, 0, 1)
    a, b = calibration(inst, ev), calibration(inst, ev, p=other, name="x")
    assert b.name == "x" and b.brier.score != a.brier.score
    _, ev2 = random_instance(20, horizon=3600, seed=1)
    with pytest.raises(InvalidInstanceError, match="another instance"):
        calibration(inst, ev2)


def test_bad_inputs_raise():
    with pytest.raises(InvalidInstanceError, match=r"scenarios\.feasible"):
        reliability([0.5, 0.5], np.ones((3, 2), bool))
    with pytest.raises(InvalidInstanceError, match=r"^p: "):
        brier_score([1.5], np.ones((1, 2), bool))


def test_compare_p():
    c = compare_p([1.0, 0.5, 0.2], [1.0, 0.7, 0.2])
    assert c["max_abs_diff"] == pytest.approx(0.2)
    assert c["mean_abs_diff"] == pytest.approx(0.2 / 3)
    assert c["share_different"] == pytest.approx(1 / 3)
    assert -1 <= c["correlation"] <= 1
    with pytest.raises(InvalidInstanceError):
        compare_p([1.0], [1.0, 0.5])


def test_reliability_figure_writes_a_png(tmp_path):
    r = reliability([0.1, 0.9, 1.0], np.eye(3, dtype=bool), bins=10)
    path = reliability_figure({"a": r, "b": r}, tmp_path / "f" / "r.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_brier_by_scenario_and_difference_by_hand():
    f = np.array([[1, 0, 1], [1, 1, 0]], bool)
    a, b = [1.0, 1.0], [0.5, 0.5]
    # a: scenario 0 both feasible -> 0; scenarios 1, 2: one miss -> 0.5
    assert brier_by_scenario(a, f).tolist() == [0.0, 0.5, 0.5]
    assert brier_by_scenario(b, f).tolist() == [0.25, 0.25, 0.25]
    assert brier_by_scenario(a, f).mean() == pytest.approx(
        brier_score(a, f).score)
    d = brier_difference(a, b, f)
    per = np.array([0.25, -0.25, -0.25])
    half = 1.959964 * per.std(ddof=1) / np.sqrt(3)
    assert d["difference"] == pytest.approx(per.mean())
    assert (d["low"], d["high"]) == pytest.approx(
        (per.mean() - half, per.mean() + half), rel=1e-6)
