"""The reduced transition DAG of collects.

The full transition relation of a 24 h day holds ~10^8 pairs. The
compact structure of
:mod:`tasking_opt.engine.agility` allows an equivalent DAG with O(n + nnz) edges,
where ``nnz`` is the number of CSR entries (about 7 per collect):

* a *take* node ``c_i`` per collect ``i``;
* a *window chain* node ``w_i`` per collect: "the next collect taken is in
  the window of ``i``, at index ``>= i``"; edges ``w_i -> c_i`` (carrying
  the collect's weight) and ``w_i -> w_{i+1}`` while ``i + 1`` is in the
  same window;
* a *global chain* node ``g_i``: "the next collect taken has index
  ``>= i``"; edges ``g_i -> w_i`` and ``g_i -> g_{i+1}``;
* from every take node ``c_a`` one edge to ``w_first`` per CSR entry of
  ``a`` and one edge to ``g_far[a]``; a source ``s -> g_0``.

Within a window the collects that may follow ``a`` form a suffix starting
at ``first`` (the structure's premise) and every collect with index
``>= far[a]`` may follow ``a``, so the take nodes reachable from ``c_a``
through chain nodes only are exactly the successors of ``a``. As the
relation is transitive, the sequences of take nodes along DAG paths are
exactly the feasible collect sequences (ignoring the once-per-target rule).
Only ``w_i -> c_i`` edges carry weight, so weights stay >= 0 whenever the
collect weights do, as :func:`networkx.dag_longest_path` needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx
import numpy as np
from numpy.typing import NDArray

from ...transitions import Transitions

__all__ = ["ReducedDag", "reduced_dag", "to_networkx"]


@dataclass(frozen=True)
class ReducedDag:
    """Node numbering and edge lists of the reduced DAG.

    Node ids: take ``c_i = i``, window chain ``w_i = n + i``, global chain
    ``g_i = 2n + i``, source ``3n``.

    Attributes
    ----------
    num_collects
        ``n``.
    src, dst
        ``(m,)`` int64 edge endpoints.
    take
        ``(m,)`` collect index whose weight the edge carries, -1 for none.
    num_full_pairs
        Number of pairs of the full transition relation (for comparison).
    """

    num_collects: int
    src: NDArray[np.int64]
    dst: NDArray[np.int64]
    take: NDArray[np.int64]
    num_full_pairs: int

    @property
    def num_nodes(self) -> int:
        return 3 * self.num_collects + 1

    @property
    def num_edges(self) -> int:
        return int(self.src.shape[0])

    @property
    def source(self) -> int:
        return 3 * self.num_collects


def reduced_dag(transitions: Transitions) -> ReducedDag:
    """Build the reduced DAG of a transition structure (vectorised).

    Parameters
    ----------
    transitions
        The instance's compact transition structure.

    Returns
    -------
    ReducedDag
        Edge lists; see the module docstring for the construction.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> dag = reduced_dag(chain_instance(4).transitions)
    >>> dag.num_nodes, dag.num_edges, dag.num_full_pairs
    (13, 18, 6)
    """
    t = transitions
    n = t.num_collects
    idx = np.arange(n, dtype=np.int64)
    wptr = t.window_ptr
    # window of each collect, and whether i + 1 lies in the same window
    cw = np.repeat(np.arange(wptr.shape[0] - 1), np.diff(wptr))
    same = np.zeros(n, dtype=bool)
    if n > 1:
        same[:-1] = cw[1:] == cw[:-1]
    row = np.repeat(idx, np.diff(t.ptr))
    has_far = t.far.astype(np.int64) < n
    parts_src = [
        row,                           # c_a -> w_first (CSR entries)
        idx[has_far],                  # c_a -> g_far
        n + idx,                       # w_i -> c_i (weight of i)
        n + idx[same],                 # w_i -> w_{i+1}
        2 * n + idx,                   # g_i -> w_i
        2 * n + idx[:-1],              # g_i -> g_{i+1}
        np.array([3 * n] if n else [], dtype=np.int64),  # s -> g_0
    ]
    parts_dst = [
        n + t.first.astype(np.int64),
        2 * n + t.far.astype(np.int64)[has_far],
        idx,
        n + idx[same] + 1,
        n + idx,
        2 * n + idx[1:],
        np.array([2 * n] if n else [], dtype=np.int64),
    ]
    take = np.full(sum(p.shape[0] for p in parts_src), -1, dtype=np.int64)
    off = parts_src[0].shape[0] + parts_src[1].shape[0]
    take[off:off + n] = idx
    return ReducedDag(
        num_collects=n,
        src=np.concatenate(parts_src).astype(np.int64),
        dst=np.concatenate(parts_dst).astype(np.int64),
        take=take,
        num_full_pairs=int(t.num_successors().sum()) if n else 0,
    )


def to_networkx(
    dag: ReducedDag, weights: NDArray[np.float64] | None = None
) -> nx.DiGraph:
    """The reduced DAG as a :class:`networkx.DiGraph`.

    Parameters
    ----------
    dag
        From :func:`reduced_dag`.
    weights
        ``(n,)`` collect weights put on the ``w_i -> c_i`` edges (attribute
        ``"weight"``); zero elsewhere. Must be >= 0 for
        :func:`networkx.dag_longest_path`, which stops extending a path at a
        negative edge.

    Returns
    -------
    networkx.DiGraph
        Integer nodes as in :class:`ReducedDag`.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> inst = chain_instance(3)
    >>> g = to_networkx(reduced_dag(inst.transitions), np.ones(3))
    >>> g.number_of_nodes(), g.number_of_edges()
    (10, 12)
    """
    g = nx.DiGraph()
    g.add_nodes_from(range(dag.num_nodes))
    w = np.zeros(dag.num_edges)
    if weights is not None:
        if (np.asarray(weights) < 0).any():
            raise ValueError("edge weights must be >= 0 for a longest path")
        has = dag.take >= 0
        w[has] = np.asarray(weights, dtype=float)[dag.take[has]]
    g.add_weighted_edges_from(
        zip(dag.src.tolist(), dag.dst.tolist(), w.tolist(), strict=True)
    )
    return g
