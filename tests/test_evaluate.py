"""The one scorer: feasibility verdicts and reward statistics."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tasking_opt.engine.agility import physical_may_follow
from tasking_opt.engine.synthetic import random_instance
from tasking_opt.evaluate import (
    captures,
    cvar,
    expected_reward,
    is_feasible,
    nominal_reward,
    realised_rewards,
    score,
)
from tasking_opt.exceptions import InvalidPlanError
from tasking_opt.plan import Plan

SMALL = [random_instance(6, horizon=1800.0, seed=s,
                         window_duration=(60.0, 300.0)) for s in range(4)]


def brute_force_feasible(plan: Plan, inst) -> bool:
    """Every pair i < j of the plan, by the physical rule, in given order."""
    idx = plan.collects
    if ((idx < 0) | (idx >= inst.num_collects)).any():
        return False
    if len(set(idx.tolist())) < idx.size:
        return False
    tgt = inst.collects.target[idx]
    if len(set(tgt.tolist())) < tgt.size:
        return False
    c = inst.collects
    for i in range(idx.size):
        for j in range(i + 1, idx.size):
            a, b = idx[i], idx[j]
            if not physical_may_follow(inst.slew, c.end[a], c.los_end[a],
                                       c.start[b], c.los_start[b]):
                return False
    return True


@st.composite
def plans(draw):
    inst, _ = SMALL[draw(st.integers(0, len(SMALL) - 1))]
    n = inst.num_collects
    idx = draw(st.lists(st.integers(-1, n), max_size=6))
    if draw(st.booleans()):  # bias towards plausible, time-ordered plans
        idx = sorted(set(i for i in idx if 0 <= i < n),
                     key=lambda i: inst.collects.start[i])
    return inst, Plan(np.asarray(idx, dtype=np.int64))


@settings(max_examples=400, deadline=None)
@given(plans())
def test_is_feasible_matches_brute_force(case):
    inst, plan = case
    assert bool(is_feasible(plan, inst)) == brute_force_feasible(plan, inst)


def test_reasons(two_windows, chain3):
    assert is_feasible(Plan([0, 3]), two_windows).reason.startswith(
        "target 'X'")
    assert is_feasible(Plan([0, 9]), two_windows).reason == "unknown collect 9"
    assert is_feasible(Plan([1, 1]), two_windows).reason == "collect 1 taken twice"
    r = is_feasible(Plan([1, 0]), chain3).reason
    assert "may not follow" in r and "slew and settle need" in r
    assert is_feasible(Plan([]), chain3).ok


def test_rewards_by_hand(two_windows):
    inst = two_windows
    # p: collect 0 feasible in 2 of 4 scenarios, the rest always
    assert inst.p.tolist() == [0.5, 1, 1, 1, 1]
    plan = Plan([0, 2])
    assert nominal_reward(plan, inst) == 2.0
    assert expected_reward(plan, inst) == 1.5
    assert realised_rewards(plan, inst).tolist() == [1.0, 1.0, 2.0, 2.0]


def test_realised_counts_distinct_targets(two_windows):
    # an infeasible plan taking X twice still earns X once per scenario
    plan = Plan([1, 2, 3])
    assert realised_rewards(plan, two_windows).max() == 2.0


def test_score_with_evaluation(random8):
    inst, ev = random8
    plan = Plan([0])
    s = score(plan, inst, ev)
    r = realised_rewards(plan, inst, ev.feasible)
    assert s.feasible and s.num_evaluation == ev.num_scenarios
    assert s.realised_mean == pytest.approx(r.mean())
    assert s.realised_sd == pytest.approx(r.std(ddof=1))
    assert s.realised_q05 <= s.realised_q50 <= s.realised_q95


def test_plan_for_other_instance(chain3, two_windows):
    plan = Plan([0], instance_fingerprint=two_windows.fingerprint)
    assert "another instance" in is_feasible(plan, chain3).reason


# -- backup collects, CVaR and thresholds -----------------------------------
def test_backup_counts_the_target_once_per_scenario(two_windows):
    inst = two_windows
    # X on both passes: collect 0 fails in scenarios 0-1, collect 3 never
    one = Plan([0], max_collects_per_target=2)
    both = Plan([0, 3], max_collects_per_target=2)
    assert realised_rewards(one, inst).tolist() == [0.0, 0.0, 1.0, 1.0]
    assert realised_rewards(both, inst).tolist() == [1.0, 1.0, 1.0, 1.0]
    # the sum of p would say 1.5; the scenario mean says 1
    assert expected_reward(both, inst) == 1.0
    assert nominal_reward(both, inst) == 1.0
    assert is_feasible(both, inst).ok


def test_backups_need_the_allowance_and_other_windows(two_windows):
    inst = two_windows
    assert "taken twice" in is_feasible(Plan([0, 3]), inst).reason
    r = is_feasible(Plan([0, 1], max_collects_per_target=2), inst).reason
    assert "window 0" in r and "other windows" in r
    r = is_feasible(Plan([0, 3, 4], max_collects_per_target=2), inst).reason
    assert "3 times" in r and "allows 2" in r


@pytest.mark.parametrize("bad", [0, -1, 1.5, True])
def test_bad_backup_count(bad):
    with pytest.raises(InvalidPlanError, match="max_collects_per_target"):
        Plan([0], max_collects_per_target=bad)


def test_captures(two_windows):
    targets, cap = captures(Plan([0, 2, 3], max_collects_per_target=2),
                            two_windows)
    assert targets.tolist() == [0, 1]
    assert cap.all()


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(0, 100), min_size=1, max_size=30),
       st.floats(0.01, 1.0))
def test_cvar_is_the_rockafellar_uryasev_maximum(values, alpha):
    r = np.asarray(values)
    # the maximum of eta - sum(max(0, eta - r)) / (alpha S) is at an r_k
    ru = max(e - np.maximum(e - r, 0).sum() / (alpha * r.size) for e in r)
    assert cvar(r, alpha) == pytest.approx(ru, abs=1e-9)
    assert r.min() - 1e-9 <= cvar(r, alpha) <= r.mean() + 1e-9


def test_cvar_by_hand():
    assert cvar([4.0, 1.0, 3.0, 2.0], 0.5) == 1.5
    assert cvar([4.0, 1.0, 3.0, 2.0], 1.0) == 2.5
    assert cvar([4.0, 1.0, 3.0, 2.0], 0.25) == 1.0


@pytest.mark.parametrize("alpha", [0.0, -0.1, 1.5, float("nan")])
def test_bad_alpha(alpha, random8):
    inst, ev = random8
    with pytest.raises(ValueError, match=r"alpha must be in \(0, 1\]"):
        score(Plan([0]), inst, ev, alpha=alpha)


def test_score_reports_cvar_and_threshold(random8):
    inst, ev = random8
    plan = Plan([0])
    r = realised_rewards(plan, inst, ev.feasible)
    level = float(np.median(r))
    s = score(plan, inst, ev, alpha=0.2, threshold=level)
    assert s.cvar_alpha == 0.2
    assert s.realised_cvar == pytest.approx(cvar(r, 0.2))
    assert s.planning_cvar == pytest.approx(
        cvar(realised_rewards(plan, inst), 0.2))
    assert s.threshold_probability == pytest.approx((r >= level).mean())
    with pytest.raises(ValueError, match="threshold"):
        score(plan, inst, ev, threshold=float("nan"))
