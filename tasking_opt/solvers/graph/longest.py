"""Longest path over the transition DAG: the compiled DP and networkx.

:func:`longest_path` runs the chain DP of :mod:`tasking_opt.solvers.paths.chains`
directly on the compact transition structure, which *is* the reduced DAG of
:mod:`.dag` with the chain nodes folded into two running maxima:

    V(c) = w(c) + max(0, SG(far[c]), max over CSR entries (w, f) of SW(f))

where ``SW(i)`` is the best value of a collect of ``i``'s window at index
``>= i`` (the window chain node ``w_i``) and ``SG(i)`` the best value at any
index ``>= i`` (the global chain node ``g_i``), in decreasing start time.
It reads the instance's own arrays: about 60 bytes a collect and nothing
per entry (a per-entry list would need tens of GB on the largest days).
:func:`longest_path_nx` solves the same
problem with :func:`networkx.dag_longest_path` on the explicit reduced DAG,
for verification and timing.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ...transitions import Transitions
from ..paths.chains import ChainStructure, longest_chain
from .dag import ReducedDag, reduced_dag, to_networkx

__all__ = ["DagArrays", "available_memory", "longest_path", "longest_path_nx"]


def available_memory() -> int | None:
    """``MemAvailable`` of the machine, bytes (None where unknown).

    Examples
    --------
    >>> m = available_memory()
    >>> m is None or m > 0
    True
    """
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


class DagArrays:
    """The chain DP's view of the transition structure, made once per solve.

    Parameters
    ----------
    transitions
        The compact transition structure (its arrays are not copied).
    start
        ``(n,)`` collect start times.
    """

    @staticmethod
    def memory_estimate(transitions: Transitions,
                        relaxation: str = "plain") -> int:
        """Bytes one DP pass needs beyond the instance.

        The plain path: the start order and six work arrays per collect
        (nothing per entry). The no-return path: its own copy of the kept
        entries (instance index dtype) and ~25 work arrays per collect;
        the ng path its label tables on top.
        """
        n = transitions.num_collects
        if relaxation == "plain":
            return 64 * n
        need = 224 * n + int(np.asarray(transitions.first).itemsize
                             * transitions.num_entries)
        if relaxation == "ng":
            from ..paths.ngchains import NgChains

            need += NgChains.memory_estimate(n)
        return need

    def __init__(self, transitions: Transitions, start: NDArray) -> None:
        self.n = transitions.num_collects
        self.chains = ChainStructure.from_transitions(transitions, start)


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
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> inst = chain_instance(3)
    >>> arr = DagArrays(inst.transitions, inst.collects.start)
    >>> longest_path(arr, np.array([1.0, 0.0, 2.0]))
    (3.0, [0, 2])
    """
    value, path, _ = longest_chain(arrays.chains, weights)
    return value, path.tolist()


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

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> inst = chain_instance(3)
    >>> longest_path_nx(inst.transitions, np.ones(3))
    (3.0, [0, 1, 2])
    """
    import networkx as nx

    dag = reduced_dag(transitions) if dag is None else dag
    g = to_networkx(dag, weights)
    nodes = nx.dag_longest_path(g, weight="weight", default_weight=0)
    w = np.asarray(weights, dtype=float)
    path = [v for v in nodes if v < dag.num_collects and w[v] > 0]
    return float(w[path].sum()) if path else 0.0, path
