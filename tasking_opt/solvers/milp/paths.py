"""Forward and backward longest-path values on the compact network, in C.

For collect weights ``w`` (any sign) the Lagrangian fixing test needs, for every
collect ``a``, the best value ``f(a)`` of a feasible sequence *ending* at
``a`` and the best value ``g(a)`` of one *starting* at ``a`` (both count
``w_a``). Both are longest paths on the acyclic network of the flow
formulation (:mod:`.flow`): collect nodes, a suffix chain ``S`` and window
chains ``U``, about ``5 m + E`` arcs.

A longest path in a DAG is a shortest path with costs ``-w``; negative
costs rule out Dijkstra, but every arc goes forward in time, so with the
potential ``M * time`` (``M`` = largest weight over the shortest time step
an arc leaving a collect can make) every reduced cost is ``>= 0``:

    cost(u -> v) = M * (t_v - t_u) - [u is a collect] * w_u.

``scipy.sparse.csgraph.dijkstra`` then gives all values in one compiled
call (about 0.1-0.5 s on 10^5 collects and 10^6 entries), where the
numpy batch DP of :mod:`.lagrangian` needs one Python step per batch of
simultaneous collects. The values are exact up to floating-point rounding
of the potentials (about ``1e-12 * M * horizon`` per arc); callers compare
with a tolerance (:data:`VALUE_TOL`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from ...instance import Instance
from .subset import LocalStructure, local_structure

__all__ = ["VALUE_TOL", "PathValues"]

# Relative rounding allowance of values from potentials M * t (t up to a day,
# summed over up to ~10^6 arcs): fixing decisions keep this much slack.
VALUE_TOL = 1e-7


class PathValues:
    """Longest-path values over the collects ``ls.idx`` for any weights.

    Parameters
    ----------
    instance
        The instance.
    idx
        Sorted global collect indices (default: all).
    wmax
        Upper bound on the weights that will be passed (fixes ``M``).
    """

    def __init__(
        self,
        instance: Instance,
        wmax: float,
        idx: NDArray[np.int64] | None = None,
        ls: LocalStructure | None = None,
    ) -> None:
        ls = local_structure(instance, idx) if ls is None else ls
        self.ls = ls
        m = ls.size
        self.m = m
        c = instance.collects
        start = np.asarray(c.start, dtype=np.float64)[ls.idx]
        end = np.asarray(c.end, dtype=np.float64)[ls.idx]
        # node layout: collects 0..m-1, S_i = m + i (i = 0..m-1),
        # U_i = 2m + i, source R = 3m, sink Z = 3m + 1
        S, U, R, Z = m, 2 * m, 3 * m, 3 * m + 1
        self.N = 3 * m + 2
        t0 = float(start.min()) - 1.0 if m else 0.0
        t1 = float(end.max()) + 1.0 if m else 1.0
        sufmin = (np.minimum.accumulate(start[::-1])[::-1]
                  if m else np.zeros(0))
        t = np.concatenate([start, sufmin, start, [t0, t1]])
        ar = np.arange(m, dtype=np.int64)
        jm = ls.far < m
        nl = np.flatnonzero(~ls.last_in_window)
        E = ls.entry_from.shape[0]
        # arcs (u, v); out_of[k] = collect whose weight the arc carries
        # forward (arcs leaving a collect), into[k] the same backward
        # (arcs entering a collect in the reversed graph = leaving it here)
        us = [ar[:-1] + S, ar + S, nl + U, ar + U, ar[jm],
              ls.entry_from, np.full(m, R), ar]
        vs = [ar[1:] + S, ar, nl + 1 + U, ar, ls.far[jm] + S,
              ls.entry_to + U, ar, np.full(m, Z)]
        u = np.concatenate(us).astype(np.int64)
        v = np.concatenate(vs).astype(np.int64)
        n_chain = max(m - 1, 0) + m + nl.shape[0] + m
        wsrc = np.concatenate([
            np.full(n_chain, -1, dtype=np.int64), ar[jm], ls.entry_from,
            np.full(m, -1, dtype=np.int64), ar,
        ])
        # the largest weight per second an arc out of a collect can carry
        dt_out = t[v] - t[u]
        has = wsrc >= 0
        step = float(dt_out[has].min()) if has.any() else 1.0
        self.M = (max(float(wmax), 1e-12) / max(step, 1e-9)) * (1 + 1e-9)
        self.t = t
        self._R, self._Z = R, Z
        self.num_arcs = int(u.shape[0])
        base = self.M * dt_out
        del dt_out
        # One CSR layout per direction, fixed; only the arc costs change
        # between calls. Kept lean (int32 indices, costs and weight owners
        # stored in CSR order): a 17,000-target day has ~10^7 arcs.
        self._f = self._layout(u, v, base, wsrc)
        self._b = self._layout(v, u, base, wsrc)  # reversed: same costs
        del E

    def _layout(
        self, a: NDArray, b: NDArray, base: NDArray, wsrc: NDArray
    ) -> tuple[NDArray, NDArray, NDArray, NDArray, NDArray]:
        order = np.lexsort((b, a))
        indptr = np.concatenate(
            [[0], np.cumsum(np.bincount(a, minlength=self.N))]
        ).astype(np.int32)
        ws = wsrc[order]
        has = np.flatnonzero(ws >= 0).astype(np.int32)
        return (indptr, b[order].astype(np.int32), base[order], has,
                ws[has].astype(np.int32))

    def _graph(self, which: tuple, w: NDArray) -> csr_matrix:
        indptr, indices, base, has, owner = which
        data = base.copy()
        data[has] -= w[owner]
        np.maximum(data, 1e-300, out=data)  # explicit zeros are arcs
        return csr_matrix((data, indices, indptr), shape=(self.N, self.N))

    def values(
        self, w: NDArray[np.float64], backward: bool = True
    ) -> tuple[NDArray, NDArray | None, float, NDArray[np.int64]]:
        """Values ``f``, ``g`` and the best path for local weights ``w``.

        Parameters
        ----------
        w
            ``(m,)`` weights per local collect, ``w <= wmax`` (negative
            allowed: arcs out of a collect then only cost more).
        backward
            Also compute ``g`` (else None).

        Returns
        -------
        f, g, best, path
            ``f[a]`` best value of a sequence ending at ``a`` (``w_a``
            included), ``g[a]`` of one starting at ``a``, the longest path
            value and its local collects in order.
        """
        m = self.m
        w = np.asarray(w, dtype=np.float64)
        if m == 0:
            z = np.zeros(0)
            return z, z, 0.0, np.zeros(0, dtype=np.int64)
        gf = self._graph(self._f, w)
        d, pred = dijkstra(gf, indices=self._R, return_predecessors=True)
        f = self.M * (self.t[:m] - self.t[self._R]) - d[:m] + w
        best = float(self.M * (self.t[self._Z] - self.t[self._R])
                     - d[self._Z])
        path = []
        x = int(pred[self._Z])
        while x >= 0 and x != self._R:
            # a zero-weight collect only passes through: leave it out
            if x < m and w[x] != 0:
                path.append(x)
            x = int(pred[x])
        path_arr = np.asarray(path[::-1], dtype=np.int64)
        g = None
        if backward:
            gb = self._graph(self._b, w)
            db = dijkstra(gb, indices=self._Z)
            g = self.M * (self.t[self._Z] - self.t[:m]) - db[:m]
        return f, g, max(best, 0.0), path_arr
