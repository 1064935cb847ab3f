"""Longest path over the transition DAG: an own DP and networkx.

:func:`longest_path` runs the DP directly on the compact transition
structure, which *is* the reduced DAG of :mod:`.dag` with the chain nodes
folded into two running maxima:

    V(c) = w(c) + max(0, SG(far[c]), max over CSR entries (w, f) of SW(f))

where ``SW(i)`` is the best value of a collect of ``i``'s window at index
``>= i`` (the window chain node ``w_i``) and ``SG(i)`` the best value at any
index ``>= i`` (the global chain node ``g_i``). Collects are processed in
decreasing start time: every successor starts later, so its value is known.
``SW`` is extended when a value is set (``i + 1`` of the same window starts
later, so it is already final); ``SG`` is extended lazily down to the
queried index, which only touches successors of the collect being
processed, so the whole DP is O(n + nnz).

It is a scalar loop over Python lists: the dependencies are sequential in
time and a numpy batch of independent collects (start times closer than a
collect duration) holds about one collect on a 1200-target day, so numpy
per-batch overhead would cost more than it saves. :func:`longest_path_nx`
solves the same problem with :func:`networkx.dag_longest_path` on the
explicit reduced DAG, for verification and timing.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ...agility import Transitions
from .dag import ReducedDag, reduced_dag, to_networkx

__all__ = ["DagArrays", "available_memory", "longest_path", "longest_path_nx"]

_NEG = float("-inf")


def available_memory() -> int | None:
    """``MemAvailable`` of the machine, bytes (None where unknown)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


class DagArrays:
    """Plain-list copies of the transition structure, made once per solve.

    The DP indexes single elements millions of times; Python lists are
    several times faster than numpy arrays at that.
    """

    @staticmethod
    def memory_estimate(transitions: Transitions) -> int:
        """Bytes the lists take: a pointer and an int object (28 bytes;
        indices above 256 are not cached) per entry, and a few per collect.
        """
        return 36 * transitions.num_entries + 200 * transitions.num_collects

    def __init__(self, transitions: Transitions, start: NDArray) -> None:
        t = transitions
        self.n = t.num_collects
        self.far = t.far.tolist()
        self.ptr = t.ptr.tolist()
        self.first = t.first.tolist()
        wptr = t.window_ptr
        cw = np.repeat(np.arange(wptr.shape[0] - 1), np.diff(wptr))
        nxt_same = np.zeros(self.n, dtype=bool)
        if self.n > 1:
            nxt_same[:-1] = cw[1:] == cw[:-1]
        self.same_next = nxt_same.tolist()
        # decreasing start; equal starts cannot follow each other
        self.order = np.argsort(-np.asarray(start), kind="stable").tolist()


def longest_path(
    arrays: DagArrays, weights: NDArray[np.float64]
) -> tuple[float, list[int]]:
    """Maximum-weight feasible collect sequence (targets may repeat).

    Parameters
    ----------
    arrays
        :class:`DagArrays` of the instance.
    weights
        ``(n,)`` collect weights, >= 0.

    Returns
    -------
    value, path
        Total weight and collect indices in time order (collects of weight
        0 left out).

    Examples
    --------
    >>> from tasking_opt.synthetic import chain_instance
    >>> inst = chain_instance(3)
    >>> arr = DagArrays(inst.transitions, inst.collects.start)
    >>> longest_path(arr, np.array([1.0, 0.0, 2.0]))
    (3.0, [0, 2])
    """
    n = arrays.n
    w = np.asarray(weights, dtype=float).tolist()
    far, ptr, first = arrays.far, arrays.ptr, arrays.first
    same_next = arrays.same_next
    val = [0.0] * n
    nxt = [-1] * n
    sw = [0.0] * n          # best value in own window at index >= i
    swi = [-1] * n          # ... and where
    sg = [_NEG] * (n + 1)   # best value at index >= i (lazy)
    sgi = [-1] * (n + 1)
    g = n                   # sg[g:] is final
    for c in arrays.order:
        best, arg = 0.0, -1
        f = far[c]
        if f < n:
            while g > f:  # extend the global suffix maximum down to f
                g -= 1
                if val[g] >= sg[g + 1]:
                    sg[g], sgi[g] = val[g], g
                else:
                    sg[g], sgi[g] = sg[g + 1], sgi[g + 1]
            if sg[f] > best:
                best, arg = sg[f], sgi[f]
        for k in range(ptr[c], ptr[c + 1]):
            i = first[k]
            if sw[i] > best:
                best, arg = sw[i], swi[i]
        v = w[c] + best
        val[c], nxt[c] = v, arg
        if same_next[c] and sw[c + 1] > v:
            sw[c], swi[c] = sw[c + 1], swi[c + 1]
        else:
            sw[c], swi[c] = v, c
    if n == 0:
        return 0.0, []
    start = int(np.argmax(val))
    total = val[start]
    path = []
    c = start
    while c >= 0:
        # a zero-weight collect only passes through: leave it out, which
        # keeps the path feasible (transitivity) and its value
        if w[c] > 0:
            path.append(c)
        c = nxt[c]
    return float(total), path


def longest_path_nx(
    transitions: Transitions,
    weights: NDArray[np.float64],
    dag: ReducedDag | None = None,
) -> tuple[float, list[int]]:
    """The same longest path with :func:`networkx.dag_longest_path`.

    Parameters
    ----------
    transitions
        The compact transition structure.
    weights
        ``(n,)`` collect weights, >= 0.
    dag
        A prebuilt :func:`~.dag.reduced_dag` (built here if None).

    Returns
    -------
    value, path
        Total weight and collect indices (take nodes) in time order.
    """
    import networkx as nx

    dag = reduced_dag(transitions) if dag is None else dag
    g = to_networkx(dag, weights)
    nodes = nx.dag_longest_path(g, weight="weight", default_weight=0)
    w = np.asarray(weights, dtype=float)
    path = [v for v in nodes if v < dag.num_collects and w[v] > 0]
    return float(w[path].sum()) if path else 0.0, path
