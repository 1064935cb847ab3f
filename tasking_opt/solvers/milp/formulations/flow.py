"""The flow formulation: a unit flow on a compact transition network.

A plan is a path through the collects in time order. Listing every arc
``a -> b`` of the transition DAG costs as many arcs as there are compatible
pairs (10^8 on a big day). The compact structure lets two kinds of *waiting
node* stand in for all of them, exactly:

* a suffix chain ``S_0 -> S_1 -> ... -> S_m`` (one node per collect index):
  from ``S_i`` the path may take any collect ``j >= i``; collect ``a``
  enters it at ``S_far[a]``, which covers every successor beyond ``far[a]``;
* a chain ``U_i -> U_{i+1}`` inside every window: from ``U_i`` the path may
  take any later collect of that window; collect ``a`` enters window ``w``
  at ``U_first`` for each entry of its compact row.

Arcs: ``S_i -> i``, ``U_i -> i``, ``a -> S_far[a]``, one per compact entry,
plus the chains -- about ``5 m + E`` in all. The network is acyclic (every
arc goes forward in time, ties forward in index), so an integral unit flow
is one path; and when only ``x`` (flow into collects) is integral, every
path of a flow decomposition visits exactly the collects with ``x = 1``, so
arc flows may stay continuous.

Entries into a window of the collect's own target are left out (see
:mod:`~tasking_opt.solvers.paths.restricted`): no feasible plan uses them.
The LP relaxation then only loses integrality through the
at-most-one-per-target rows and equals their Lagrangian dual over the path
polytope, often the MILP optimum where the pairwise LP sits near the
trivial bound. Its drawback is speed: dual simplex is slow on this
degenerate network LP (docs/milp.md).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ....exceptions import SolverError
from ...paths.restricted import LocalStructure
from .model import LinearModel
from .pairwise import add_target_rows

__all__ = ["FlowFormulation"]


class FlowFormulation:
    """Builds the flow model on a local structure and completes warm starts.

    Parameters
    ----------
    ls
        The local transition structure of the collects in the model.
    """

    name = "flow"

    def __init__(self, ls: LocalStructure) -> None:
        self.ls = ls
        m = ls.size
        self._nonlast = np.flatnonzero(~ls.last_in_window)
        self._rank = np.cumsum(~ls.last_in_window) - 1
        self._m = m

    def build(self, model: LinearModel) -> None:
        """Add the columns and rows of the flow formulation to ``model``.

        The collect block ``x`` must be the model's first block.
        """
        ls, m = self.ls, self._m
        E = ls.entry_from.shape[0]
        ar = np.arange(m, dtype=np.int64)
        x = model.add_columns("x", m, 0.0, 1.0, integer=True)
        ts = model.add_columns("take_from_suffix", m)
        tu = model.add_columns("take_from_window", m)
        ss = model.add_columns("wait_suffix", m)
        nl = self._nonlast
        su = model.add_columns("wait_window", nl.shape[0])
        jp = model.add_columns("jump_far", m)
        en = model.add_columns("enter_window", E)
        self.offsets = {"x": x, "ts": ts, "tu": tu, "ss": ss, "su": su,
                        "jp": jp, "en": en}

        # inflow of collect i: x_i = take_from_suffix_i + take_from_window_i
        model.add_rows(
            "collect_in", m,
            np.concatenate([ar, ar, ar]),
            np.concatenate([x + ar, ts + ar, tu + ar]),
            np.concatenate([np.ones(m), -np.ones(2 * m)]), 0.0, 0.0,
        )
        # outflow of collect a: x_a = jump_a + sum of its window entries
        model.add_rows(
            "collect_out", m,
            np.concatenate([ar, ar, ls.entry_from]),
            np.concatenate([x + ar, jp + ar, en + np.arange(E)]),
            np.concatenate([np.ones(m), -np.ones(m + E)]), 0.0, 0.0,
        )
        # suffix node S_i: in (wait from S_{i-1}, jumps) - out = -[i == 0]
        jm = ls.far < m  # jumps to S_m go straight to the sink
        rhs = np.zeros(m)
        if m:
            rhs[0] = -1.0
        model.add_rows(
            "suffix_node", m,
            np.concatenate([ar[1:], ls.far[jm], ar, ar]),
            np.concatenate([ss + ar[:-1], jp + ar[jm], ss + ar, ts + ar]),
            np.concatenate([np.ones(max(m - 1, 0) + int(jm.sum())),
                            -np.ones(2 * m)]),
            rhs, rhs,
        )
        # window node U_i: in (wait from U_{i-1}, entries) - out = 0
        k = nl.shape[0]
        model.add_rows(
            "window_node", m,
            np.concatenate([nl + 1, ls.entry_to, nl, ar]),
            np.concatenate([su + np.arange(k), en + np.arange(E),
                            su + np.arange(k), tu + ar]),
            np.concatenate([np.ones(k + E), -np.ones(k + m)]), 0.0, 0.0,
        )
        add_target_rows(model, self.ls, x)

    def complete(self, chosen: NDArray[np.int64], ncols: int) -> NDArray:
        """Full column values of the path through local collects ``chosen``.

        Parameters
        ----------
        chosen
            Local collect indices in plan (time) order.
        ncols
            Number of columns of the model (the rest are left 0).

        Raises
        ------
        SolverError
            If consecutive collects are not an allowed transition.
        """
        ls, o, m = self.ls, self.offsets, self._m
        v = np.zeros(ncols)
        at_suffix = 0  # the path starts at S_0
        prev = -1
        order = np.argsort(ls.entry_from, kind="stable")
        ef, et = ls.entry_from[order], ls.entry_to[order]
        for c in [int(i) for i in chosen]:
            if prev >= 0:
                if c >= ls.far[prev]:
                    v[o["jp"] + prev] = 1.0
                    at_suffix = int(ls.far[prev])
                else:
                    lo, hi = np.searchsorted(ef, [prev, prev + 1])
                    cand = et[lo:hi]
                    # the entry into c's window: the last one at or below c
                    # whose window chain reaches c
                    j = _entry_reaching(cand, c, ls.last_in_window)
                    if j < 0:
                        raise SolverError(
                            f"warm start: collect {ls.idx[c]} may not "
                            f"follow {ls.idx[prev]}"
                        )
                    v[o["en"] + order[lo + j]] = 1.0
                    u = int(cand[j])
                    v[o["su"] + self._rank[u:c]] = 1.0
                    v[o["tu"] + c] = 1.0
                    v[o["x"] + c] = 1.0
                    prev = c
                    continue
            if c < at_suffix:
                raise SolverError(
                    f"warm start: collect {ls.idx[c]} out of order"
                )
            v[o["ss"] + np.arange(at_suffix, c)] = 1.0
            v[o["ts"] + c] = 1.0
            v[o["x"] + c] = 1.0
            prev = c
        if prev >= 0:
            v[o["jp"] + prev] = 1.0
            at_suffix = int(ls.far[prev])
        v[o["ss"] + np.arange(at_suffix, m)] = 1.0
        return v


def _entry_reaching(
    cand: NDArray[np.int64], c: int, last: NDArray[np.bool_]
) -> int:
    """Position in ``cand`` of an entry whose window chain reaches ``c``."""
    for j in np.flatnonzero(cand <= c)[::-1]:
        u = int(cand[j])
        if not last[u:c].any():  # same window, chain unbroken up to c
            return int(j)
    return -1
