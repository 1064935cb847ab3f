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


def _group_rows(model: LinearModel, name: str, key: NDArray, x0: int,
                cap: int, over: NDArray | None = None) -> None:
    """``sum_{c in group} x_c <= cap`` for every group of ``key`` that has
    more than ``cap`` members (``over``: members counted, default 1 each);
    smaller groups need no row, their bounds already say it."""
    _, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
    if over is not None:
        cnt = over
    keep = cnt[inv] > cap
    rows_of = np.cumsum(cnt > cap) - 1  # row number of each group kept
    model.add_rows(
        name, int((cnt > cap).sum()),
        rows_of[inv[keep]], x0 + np.flatnonzero(keep), 1.0, -np.inf,
        float(cap),
    )


def add_target_rows(model: LinearModel, ls: LocalStructure, x0: int) -> None:
    """``sum_{c of t} x_c <= 1`` for every target with two or more collects.

    Targets with one collect need no row: ``x_c <= 1`` is its bound. With
    backups (``ls.max_per_target = m > 1``) the rows are one per window
    (``<= 1``) and, for targets with more than ``m`` windows,
    ``sum_{c of t} x_c <= m``.
    """
    m = ls.max_per_target
    if m == 1:
        _group_rows(model, "one_per_target", ls.target, x0, 1)
        return
    _group_rows(model, "one_per_window", ls.window, x0, 1)
    # windows per target, as every collect of the target sees it
    tw = np.unique(np.stack([ls.target, ls.window]), axis=1)
    _, wins = np.unique(tw[0], return_counts=True)
    _group_rows(model, "backups_per_target", ls.target, x0, m, over=wins)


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
        pairs = conflict_pairs(self.instance, self.ls.idx,
                               same_target=self.ls.max_per_target > 1)
        if self.ls.max_per_target > 1:
            # pairs inside a window are the window rows' business
            w = self.ls.window
            pairs = pairs[w[pairs[:, 0]] != w[pairs[:, 1]]]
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
