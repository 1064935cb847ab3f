"""The transition builder: its structure against the pairwise rule."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.engine.agility import build_transitions, physical_may_follow
from tasking_opt.engine.synthetic import random_instance
from tasking_opt.transitions import SlewModel

from ..helpers import may_follow_matrix


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_structure_equals_pairwise_rule(seed):
    inst, _ = random_instance(25, horizon=4 * 3600.0, seed=seed,
                              window_duration=(100.0, 400.0))
    n = inst.num_collects
    full = may_follow_matrix(inst)
    a, b = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    assert np.array_equal(inst.may_follow(a, b), full)
    for i in range(0, n, max(1, n // 40)):
        assert np.array_equal(inst.successors(i), np.flatnonzero(full[i]))
    assert np.array_equal(inst.transitions.num_successors(), full.sum(1))


@pytest.mark.parametrize("rate", [0.3, 0.6, 1.0, 3.0])
def test_walk_and_scan_agree_with_the_rule(rate):
    """Windows whose line of sight turns slower than the slew are built by
    the staircase walk, the others pair by pair; at these rates the day
    mixes both, and the relation must be exactly the physical one wherever
    nothing is dropped (and never claim an impossible transition)."""
    from tasking_opt.engine import agility

    inst, _ = random_instance(30, horizon=3 * 3600.0, seed=4,
                              window_duration=(100.0, 400.0))
    c = inst.collects
    slew = SlewModel(rate=rate, settle=1.0)
    tr, dropped = build_transitions(c.window, c.start, c.end, c.los_start,
                                    c.los_end, slew, inst.num_windows)
    wptr = tr.window_ptr
    walk = agility._turn(c.los_start, np.asarray(c.window, np.int64),
                         c.start, rate, inst.num_windows)
    assert walk.any()
    n = inst.num_collects
    a, b = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    got = tr.may_follow(a, b)
    full = physical_may_follow(slew, c.end[a], c.los_end[a], c.start[b],
                               c.los_start[b])
    assert not (got & ~full).any()
    assert int((full & ~got).sum()) == dropped
    # same arrays as the pair-by-pair scan of every row
    g = agility._Geometry(c.start, c.end, c.los_start, c.los_end, slew)
    (_, rw, rf), d2 = agility._scan_rows(
        np.arange(n), np.asarray(c.window, np.int64), wptr, g,
        *_lo_far(tr, c, slew))
    assert d2 == dropped
    assert np.array_equal(rw, tr.window) and np.array_equal(rf, tr.first)


def _lo_far(tr, c, slew):
    # the scan starts anywhere at or before the first possible window
    far = tr.far.astype(np.int64)
    return np.zeros_like(far), far


def test_structure_is_compact(day1200):
    inst, _ = day1200
    n = inst.num_collects
    # far fewer entries than pairs within the agility horizon
    assert inst.transitions.num_entries < 10 * n
    assert n > 20_000


def test_non_monotone_geometry_reports_dropped():
    # collect 1 lies where the LOS has swung away: a slow slew makes it
    # unreachable while the earlier collect 0 of the same window is reachable
    slew = SlewModel(rate=0.1, settle=0.0)
    cw = np.array([0, 1, 1, 1])
    start = np.array([0.0, 10.0, 20.0, 30.0])
    end = start + 1.0
    x, y = np.array([1.0, 0, 0]), np.array([0, 1.0, 0])
    ls = np.array([x, x, y, x])
    tr, dropped = build_transitions(cw, start, end, ls, ls, slew, 2)
    ok = physical_may_follow(slew, end[0], ls[0], start[1:], ls[1:])
    assert ok.tolist() == [True, False, True]
    # the suffix keeps only collect 3: collect 1 is dropped, plans stay safe
    assert dropped == 1
    assert tr.successors(0).tolist() == [3]
