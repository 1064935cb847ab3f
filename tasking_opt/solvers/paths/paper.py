"""The paper's graph planner: one label per collect with a visited check.

SatelliteTasking.jl (``solve_graph`` with ``allow_repeats = false``) walks
the collects in time order and keeps one label per collect: the best value
of a path ending there, its predecessor and the set of targets on that
path. Collect ``j`` takes the best label of a predecessor ``i`` (any ``i``
that ``j`` may follow) *whose path does not hold j's target*, or starts a
path of its own. That makes every path visit a target at most once, but it
is a heuristic: a label that is discarded for holding ``t_j`` could have
been the prefix of a better plan, so the result is no upper bound.

The Julia code loops over every pair of the full transition relation (the
paper's 34,377 s on 1200 targets). Here the same labels come from two
candidate sets per collect ``j``, with identical result up to ties:

* *released* labels: collects that ended at least the slew horizon ``H``
  before ``j`` starts, so ``j`` may follow them whatever the geometry. A
  ``num_targets x n`` boolean matrix says which released paths hold which
  target, so the best one lacking ``t_j`` is one masked argmax;
* the *band*: collects ending within ``H`` before ``j`` starts, checked
  with the exact transition structure (vectorised).

Path target sets are also rows of a packed bit matrix (``n x num_targets /
8`` bytes). Both matrices grow as ``n x num_targets`` and the masked argmax
makes the method O(n^2) like the original (with a small constant), so
:func:`paper_longest_path` refuses instances that would need more than
``max_memory`` bytes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ...exceptions import SolverError
from ...instance import Instance

__all__ = ["paper_longest_path"]


def paper_longest_path(
    instance: Instance,
    weights: NDArray[np.float64],
    max_memory: float = 2.0e9,
) -> tuple[float, list[int]]:
    """The paper's label-correcting longest path, targets once per path.

    Parameters
    ----------
    instance
        The instance.
    weights
        ``(n,)`` collect weights (reward, or reward x p), >= 0.
    max_memory
        Bytes allowed for the visited-target matrices.

    Returns
    -------
    value, path
        Path value and collects in time order; no target repeats.

    Raises
    ------
    SolverError
        If the matrices would need more than ``max_memory`` bytes.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> inst = chain_instance(3)
    >>> paper_longest_path(inst, np.ones(3))
    (3.0, [0, 1, 2])
    """
    c = instance.collects
    n, nt = instance.num_collects, instance.num_targets
    if n == 0:
        return 0.0, []
    row_bytes = (nt + 7) // 8
    need = n * row_bytes + n * nt
    if need > max_memory:
        raise SolverError(
            f"graph method 'paper' needs {need / 1e9:.1f} GB for "
            f"the visited-target sets of {n} collects x {nt} targets "
            f"(limit {max_memory / 1e9:.1f} GB); use method='lagrangian'"
        )
    bits = np.zeros((n, row_bytes), dtype=np.uint8)
    # released labels by target, in release order: has_t[t, k] says the
    # path of the k-th released label holds t (a contiguous row per target
    # makes "best released label lacking t" one masked argmax)
    has_t = np.zeros((nt, n), dtype=bool)
    tgt = c.target.astype(np.int64)
    byte = (tgt >> 3).tolist()
    mask_l = np.left_shift(1, tgt & 7).astype(np.uint8).tolist()
    tgt_l = tgt.tolist()
    w_l = np.asarray(weights, dtype=float).tolist()
    start, end = c.start, c.end
    horizon = instance.slew.horizon
    far = instance.transitions.far
    may_follow = instance.transitions.may_follow

    order = np.argsort(start, kind="stable")
    by_end = np.argsort(end, kind="stable")
    end_sorted = end[by_end]
    release_at = np.searchsorted(  # how many labels are released before j
        end_sorted + horizon, start, side="right")

    val = np.zeros(n)
    pred = np.full(n, -1, dtype=np.int64)
    rel_val = np.full(n, -np.inf)  # values in release order
    rel = 0
    for j in order.tolist():
        sj, tj, bj, mj = float(start[j]), tgt_l[j], byte[j], mask_l[j]
        hi = int(release_at[j])
        if hi > rel:
            ids = by_end[rel:hi]
            rel_val[rel:hi] = val[ids]
            for k, i in enumerate(ids.tolist(), start=rel):
                has_t[_targets(bits[i], nt), k] = True
            rel = hi
        best, arg = 0.0, -1
        if rel:
            masked = np.where(has_t[tj, :rel], -np.inf, rel_val[:rel])
            k = int(np.argmax(masked))
            i = int(by_end[k])
            # after the slew horizon every transition is possible, so this
            # check only guards against a structure that dropped some
            if masked[k] > 0 and (j >= far[i] or bool(may_follow(i, j))):
                best, arg = float(masked[k]), i
        # the band: ended within H before j starts, not yet released
        lo_b = int(np.searchsorted(end_sorted, sj - horizon, side="right"))
        hi_b = int(np.searchsorted(end_sorted, sj, side="right"))
        if hi_b > lo_b:
            cand = by_end[lo_b:hi_b]
            cand = cand[(bits[cand, bj] & mj) == 0]
            if cand.size:
                cand = cand[may_follow(cand, j)]
                if cand.size:
                    k = int(np.argmax(val[cand]))
                    if val[cand[k]] > best:
                        best, arg = float(val[cand[k]]), int(cand[k])
        val[j] = w_l[j] + best
        pred[j] = arg
        if arg >= 0:
            bits[j] = bits[arg]
        bits[j, bj] |= mj
    end_node = int(np.argmax(val))
    path = []
    k = end_node
    while k >= 0:
        path.append(k)
        k = int(pred[k])
    path.reverse()
    return float(val[end_node]), path


def _targets(row: NDArray[np.uint8], nt: int) -> NDArray[np.int64]:
    """Target indices set in one packed bit row."""
    return np.flatnonzero(np.unpackbits(row, bitorder="little")[:nt])
