"""Rows every formulation shares: at most one collect per target."""

from __future__ import annotations

import numpy as np

from .model import LinearModel
from .subset import LocalStructure

__all__ = ["add_target_rows"]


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
