"""The stored transition relation: queries against the pairwise rule, and
the slew model's checks."""

from __future__ import annotations

import numpy as np
import pytest

from tasking_opt.exceptions import InvalidInstanceError
from tasking_opt.transitions import SlewModel

from .helpers import may_follow_matrix


def test_successor_ranges_cover_successors(random8):
    inst, _ = random8
    for a in range(inst.num_collects):
        ranges = inst.transitions.successor_ranges(a)
        got = np.concatenate([np.arange(lo, hi) for lo, hi in ranges] +
                             [np.zeros(0, int)])
        assert np.array_equal(np.sort(got), inst.successors(a))


def test_slew_model_rejects_bad_values():
    with pytest.raises(InvalidInstanceError, match="slew_rate"):
        SlewModel(0.0, 1.0)
    with pytest.raises(InvalidInstanceError, match="settle_time"):
        SlewModel(1.0, float("nan"))


def test_may_follow_matches_brute_force_for_any_query_shape(random8):
    """The compiled may_follow gives the brute-force relation for a full
    matrix, one row against all collects, and broadcast scalars."""
    inst, _ = random8
    tr = inst.transitions
    n = inst.num_collects
    ref = may_follow_matrix(inst)
    a, b = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    assert np.array_equal(tr.may_follow(a, b), ref)
    for i in range(0, n, 7):
        assert np.array_equal(tr.may_follow(i, np.arange(n)), ref[i])
        assert np.array_equal(tr.may_follow(np.arange(n), i), ref[:, i])
    assert tr.may_follow(0, 1).shape == ()
    assert np.array_equal(tr.num_successors(), may_follow_matrix(inst).sum(1))
