"""The clique formulation: window-pair bicliques instead of conflict pairs.

All collects of one window belong to one target, so they are mutually
exclusive already. Between two windows ``W`` and ``V`` of different targets
the conflicts of a collect ``u`` of ``W`` form (with the monotone structure
of :mod:`tasking_opt.engine.agility`) one contiguous run ``V[lo_u..hi_u]`` of
``V``'s collects: the ones too close in time to ``u`` either way. Then

    sum_{u' in I_u} x_u' + sum_{v in V[lo_u..hi_u]} x_v <= 1,

with ``I_u`` the neighbours of ``u`` in ``W`` whose runs contain ``u``'s, is
a clique of the conflict graph: every pair in it conflicts (across ``W`` and
``V`` by construction, inside ``W`` or ``V`` by the one-per-target rule).
One such row per distinct rectangle ``I_u x V[lo_u..hi_u]`` covers every
conflict pair, so the model is exact; it has about ``|W| + |V|`` rows per
window pair against ``|W| x |V| / 3`` pair rows, and its LP relaxation is
that of the pairwise model plus all these cliques (``x = 1/2`` no longer
fits: a collect facing two collects of one window is already a 3-clique).
Where a collect's partners in ``V`` are not contiguous (possible only where
the transition structure is not monotone) its row is that collect and its
partners, still a clique.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ....instance import Instance
from ....transitions import ranges
from ...paths.restricted import LocalStructure
from .model import LinearModel
from .pairwise import PairwiseFormulation

__all__ = ["CliqueFormulation", "window_cliques"]

#: A rectangle grows at most this many collects either side of its anchor
#: (longer windows still get exact rows, only smaller rectangles).
_MAX_SPAN = 64


def window_cliques(
    window: NDArray[np.int64], pairs: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Cover the conflict pairs by window-pair cliques.

    Parameters
    ----------
    window
        ``(m,)`` window of each local collect; the collects of a window are
        consecutive (nondecreasing ``window``).
    pairs
        ``(P, 2)`` local conflict pairs between collects of different
        windows.

    Returns
    -------
    row, col, num_rows
        COO of the clique rows (row index, local collect) and their count.
        Every pair lies in some row; every row is a clique.

    Examples
    --------
    >>> win = np.array([0, 0, 1, 1])
    >>> r, c, n = window_cliques(win, np.array([[0, 2], [1, 2], [1, 3]]))
    >>> int(n), sorted(c[r == 0].tolist())
    (2, [0, 1, 2])
    >>> win = np.array([0, 1, 1, 1])  # 0 faces 1 and 3, not 2
    >>> r, c, n = window_cliques(win, np.array([[0, 1], [0, 3]]))
    >>> int(n), sorted(c.tolist())
    (1, [0, 1, 3])
    """
    window = np.asarray(window, dtype=np.int64)
    if pairs.shape[0] == 0:
        z = np.zeros(0, dtype=np.int64)
        return z, z, 0
    u, v, wv, starts, cnt = _partner_runs(window, pairs)
    eu, ewv = u[starts], wv[starts]
    lo = v[starts]
    hi = v[starts + cnt - 1]
    contig = hi - lo + 1 == cnt
    # a non-contiguous partner set (slew slower than the line of sight)
    # is still a clique with its collect: one row {u} + its partners
    gap_rows = np.flatnonzero(~contig)
    gv = v[np.repeat(~contig, cnt)]
    g_row = np.repeat(np.arange(gap_rows.shape[0]), cnt[gap_rows])
    k = np.flatnonzero(contig)
    eu, ewv, lo, hi = eu[k], ewv[k], lo[k], hi[k]
    key = window[eu] * (int(window.max()) + 1) + ewv  # window pair
    left, right = _grow(key, eu, lo, hi)
    # identical rectangles once
    rect = np.unique(np.stack([eu - left, eu + right, lo, hi], axis=1),
                     axis=0)
    row, col, nr = _rectangle_rows(rect)
    ng = gap_rows.shape[0]
    rows_g = np.concatenate([nr + np.arange(ng), nr + g_row])
    cols_g = np.concatenate([u[starts][gap_rows], gv])
    row = np.concatenate([row, rows_g]).astype(np.int64)
    col = np.concatenate([col, cols_g]).astype(np.int64)
    return row, col, nr + ng


def _partner_runs(
    window: NDArray[np.int64], pairs: NDArray[np.int64],
) -> tuple[NDArray[np.int64], ...]:
    """The pairs as ``(u, v)`` with ``u`` in the earlier window, sorted by
    window pair, ``u``, ``v``; ``v``'s windows, and the start and length of
    each (window pair, ``u``) run of partners."""
    a, b = pairs[:, 0], pairs[:, 1]
    swap = window[a] > window[b]
    u = np.where(swap, b, a).astype(np.int64)
    v = np.where(swap, a, b).astype(np.int64)
    wu, wv = window[u], window[v]
    order = np.lexsort((v, u, wv, wu))
    u, v, wv = u[order], v[order], wv[order]
    head = np.ones(u.shape[0], dtype=bool)
    head[1:] = (u[1:] != u[:-1]) | (wv[1:] != wv[:-1])
    starts = np.flatnonzero(head)
    cnt = np.diff(np.append(starts, u.shape[0]))
    return u, v, wv, starts, cnt


def _grow(
    key: NDArray[np.int64], eu: NDArray[np.int64], lo: NDArray[np.int64],
    hi: NDArray[np.int64],
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """How far each anchor's rectangle grows either side: over neighbours
    ``u +- d`` of the same window pair whose runs contain the anchor's."""
    n = eu.shape[0]
    left = np.zeros(n, dtype=np.int64)
    right = np.zeros(n, dtype=np.int64)
    for side, ext in ((-1, left), (1, right)):
        alive = np.ones(n, dtype=bool)
        for d in range(1, _MAX_SPAN + 1):
            j = np.arange(n) + side * d
            ok = (j >= 0) & (j < n) & alive
            jj = np.clip(j, 0, max(n - 1, 0))
            ok &= (key[jj] == key) & (eu[jj] == eu + side * d)
            ok &= (lo[jj] <= lo) & (hi[jj] >= hi)
            ext[ok] = d
            alive = ok
            if not alive.any():
                break
    return left, right


def _rectangle_rows(
    rect: NDArray[np.int64],
) -> tuple[NDArray[np.int64], NDArray[np.int64], int]:
    """COO of one row per rectangle ``[u0, u1] x [v0, v1]`` (inclusive)."""
    nr = rect.shape[0]
    nu = rect[:, 1] - rect[:, 0] + 1
    nv = rect[:, 3] - rect[:, 2] + 1
    row = np.concatenate([np.repeat(np.arange(nr), nu),
                          np.repeat(np.arange(nr), nv)])
    col = np.concatenate([ranges(rect[:, 0], nu), ranges(rect[:, 2], nv)])
    return row, col, nr


class CliqueFormulation(PairwiseFormulation):
    """The pairwise model with window-pair clique rows for the pairs."""

    name = "clique"

    def __init__(self, instance: Instance, ls: LocalStructure) -> None:
        super().__init__(instance, ls)
        self.num_cliques = 0

    def add_conflict_rows(
        self, model: LinearModel, x: int, pairs: NDArray[np.int64]
    ) -> None:
        """One clique row per rectangle of :func:`window_cliques`."""
        win = self.instance.collects.window[self.ls.idx].astype(np.int64)
        row, col, nr = window_cliques(win, pairs)
        self.num_cliques = int(nr)
        model.add_rows("clique", nr, row, x + col, 1.0, -np.inf, 1.0)
