"""The pairwise formulation (the paper's baseline, after Nag et al.).

One binary per collect, at most one collect per target, and
``x_a + x_b <= 1`` for every pair that cannot follow each other. Exact, but
its LP relaxation is weak: ``x = 1/2`` satisfies every pair row, so only
the target rows hold the LP down (to about the trivial bound, every target
at its best collect). HiGHS's clique detection, probing and cuts recover
much of that at the root, and the model is small and quick to build.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ....instance import Instance
from ...paths.restricted import LocalStructure
from .conflicts import conflict_pairs
from .model import LinearModel

__all__ = ["PairwiseFormulation", "add_target_rows"]


def add_target_rows(model: LinearModel, ls: LocalStructure, x0: int) -> None:
    """``sum_{c of t} x_c <= 1`` for every target with two or more collects.

    Targets with one collect need no row: ``x_c <= 1`` is its bound.
    """
    t = ls.target
    _, inv, cnt = np.unique(t, return_inverse=True, return_counts=True)
    keep = cnt[inv] > 1
    rows_of = np.cumsum(cnt > 1) - 1  # row number of each multi-collect target
    r = rows_of[inv[keep]]
    model.add_rows(
        "one_per_target", int((cnt > 1).sum()),
        r, x0 + np.flatnonzero(keep), 1.0, -np.inf, 1.0,
    )


class PairwiseFormulation:
    """Builds the pairwise model for the collects of a local structure."""

    name = "pairwise"

    def __init__(self, instance: Instance, ls: LocalStructure) -> None:
        self.instance = instance
        self.ls = ls
        self.num_pairs = 0

    def build(self, model: LinearModel) -> None:
        """Add ``x``, the target rows and the conflict rows."""
        m = self.ls.size
        x = model.add_columns("x", m, 0.0, 1.0, integer=True)
        self.offsets = {"x": x}
        add_target_rows(model, self.ls, x)
        pairs = conflict_pairs(self.instance, self.ls.idx)
        self.num_pairs = int(pairs.shape[0])
        self.add_conflict_rows(model, x, pairs)

    def add_conflict_rows(
        self, model: LinearModel, x: int, pairs: NDArray[np.int64]
    ) -> None:
        """``x_a + x_b <= 1`` for every conflict pair (local indices)."""
        p = pairs.shape[0]
        model.add_rows(
            "conflict", p,
            np.repeat(np.arange(p), 2), x + pairs.reshape(-1), 1.0,
            -np.inf, 1.0,
        )

    def complete(self, chosen: NDArray[np.int64], ncols: int) -> NDArray:
        """Column values of the plan ``chosen`` (local indices)."""
        v = np.zeros(ncols)
        v[self.offsets["x"] + np.asarray(chosen, dtype=np.int64)] = 1.0
        return v
