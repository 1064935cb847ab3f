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
  before ``j`` starts, so ``j`` may follow them whatever the geometry.
  Each target keeps the best released label whose path lacks it (updated
  as each label is released), so the best one lacking ``t_j`` is one
  look-up;
* the *band*: collects ending within ``H`` before ``j`` starts, checked
  with the exact transition structure (vectorised).

Path target sets are rows of a packed bit matrix (``n x num_targets / 8``
bytes), and a release costs ``O(num_targets)``, so the walk is
``O(n num_targets + band)``. :func:`paper_longest_path` refuses instances
whose ``n x num_targets`` matrices would need more than ``max_memory``
bytes; the rule counts a byte per (target, label) pair besides the bit
matrix, as the planner's first (masked-argmax) form did, so that the days
it refuses stay the same.

The walk is one compiled loop (numba), run in blocks of collects so that a
caller's clock is read between blocks (:func:`paper_path_in_time`).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from ...exceptions import SolverError
from ...instance import Instance
from ...transitions import follows
from ..base import Timer

__all__ = ["paper_longest_path", "paper_path_in_time"]

#: collects labelled per compiled call between two reads of the clock
BLOCK = 512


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
    value, path, _ = paper_path_in_time(instance, weights, None, max_memory)
    return value, path


def paper_path_in_time(
    instance: Instance,
    weights: NDArray[np.float64],
    timer: Timer | None,
    max_memory: float = 2.0e9,
) -> tuple[float, list[int], bool]:
    """:func:`paper_longest_path` that stops when ``timer`` expires.

    Returns
    -------
    value, path, finished
        With ``finished`` False the walk stopped part way: the path is the
        best label of the collects labelled so far (feasible, but it covers
        only the early part of the day).

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> paper_path_in_time(chain_instance(3), np.ones(3), Timer(60.0))
    (3.0, [0, 1, 2], True)
    """
    n, nt = instance.num_collects, instance.num_targets
    if n == 0:
        return 0.0, [], True
    need = n * ((nt + 7) // 8) + n * nt
    if need > max_memory:
        raise SolverError(
            f"graph method 'paper' needs {need / 1e9:.1f} GB for "
            f"the visited-target sets of {n} collects x {nt} targets "
            f"(limit {max_memory / 1e9:.1f} GB); use method='lagrangian'"
        )
    lab = _Labels(instance, weights)
    order = np.argsort(instance.chain_start, kind="stable")  # chain order
    done = 0
    while done < n:
        if timer is not None and timer.expired():
            break
        lab.walk(order[done:done + BLOCK])
        done = min(n, done + BLOCK)
    value, path = lab.best_path()
    return value, path, done == n


class _Labels:
    """One label per collect: value, predecessor and the path's targets.

    Path target sets are rows of a packed bit matrix ``bits``;
    ``lack_val[t]`` and ``lack_k[t]`` hold the best released label whose
    path lacks target ``t`` (its value and release position; ties go to
    the earliest released, as numpy's argmax over release order would).
    """

    def __init__(self, instance: Instance, weights: NDArray[np.float64]):
        c = instance.collects
        n, nt = instance.num_collects, instance.num_targets
        tr = instance.transitions
        self.bits = np.zeros((n, (nt + 7) // 8), dtype=np.uint8)
        self.lack_val = np.full(nt, -np.inf)
        self.lack_k = np.zeros(nt, dtype=np.int64)
        self.tgt = c.target.astype(np.int64)
        self.w = np.asarray(weights, dtype=np.float64)
        # on the chain clock, so that a fleet's earlier satellites' labels
        # are all released before a later satellite's day (every collect of
        # it may follow them); the envelope's horizon bounds every
        # satellite's
        start, end = instance.chain_start, instance.chain_end
        self.start = np.asarray(start, dtype=np.float64)
        self.horizon = float(instance.slew.horizon)
        self.structure = (tr.far, tr.ptr, tr.window, tr.first, tr.window_of)
        self.by_end = np.argsort(end, kind="stable")
        self.end_sorted = np.asarray(end[self.by_end], dtype=np.float64)
        # how many labels are released before each collect starts
        self.release_at = np.searchsorted(
            self.end_sorted + self.horizon, start, side="right")
        self.val = np.zeros(n)
        self.pred = np.full(n, -1, dtype=np.int64)
        self.rel = np.zeros(1, dtype=np.int64)  # labels released so far

    def walk(self, js: NDArray[np.int64]) -> None:
        """Label the collects ``js`` (the next ones in start order)."""
        _walk(np.ascontiguousarray(js, dtype=np.int64), self.release_at,
              self.by_end, self.end_sorted, self.start, self.horizon,
              self.tgt, self.w, *self.structure, self.val, self.pred,
              self.rel, self.bits, self.lack_val, self.lack_k)

    def best_path(self) -> tuple[float, list[int]]:
        """The best label's value and its path in time order."""
        end_node = int(np.argmax(self.val))
        path = []
        k = end_node
        while k >= 0:
            path.append(k)
            k = int(self.pred[k])
        path.reverse()
        return float(self.val[end_node]), path


@numba.njit(cache=True, nogil=True)
def _walk(js, release_at, by_end, end_sorted, start, horizon, tgt, w,
          far, ptr, window, first, window_of, val, pred, rel, bits,
          lack_val, lack_k):  # pragma: no cover - compiled
    """Label each collect of ``js``: release the labels that ended a slew
    horizon before it starts, then take the best predecessor lacking its
    target among the released labels and the band (ties: the first in end
    order, as numpy's argmax), or start a path."""
    for j in js:
        _release(release_at[j], by_end, val, rel, bits, lack_val, lack_k)
        best, arg = _best_released(j, lack_val[tgt[j]], lack_k[tgt[j]],
                                   by_end, far, ptr, window, first,
                                   window_of)
        best, arg = _best_in_band(j, best, arg, start[j] - horizon,
                                  start[j], tgt[j], by_end, end_sorted, val,
                                  bits, far, ptr, window, first, window_of)
        val[j] = w[j] + best
        pred[j] = arg
        byte, bit = tgt[j] >> 3, np.uint8(1 << (tgt[j] & 7))
        if arg >= 0:
            bits[j, :] = bits[arg, :]
        bits[j, byte] |= bit


@numba.njit(cache=True, nogil=True)
def _release(hi, by_end, val, rel, bits, lack_val,
             lack_k):  # pragma: no cover - compiled
    """Release the labels of the first ``hi`` collects by end: each
    becomes the best label lacking every target its path does not hold
    where it beats the one kept (strictly: ties keep the earlier)."""
    nt = lack_val.shape[0]
    for k in range(rel[0], hi):
        i = by_end[k]
        v = val[i]
        for t in range(nt):
            if not (bits[i, t >> 3] >> (t & 7)) & 1 and v > lack_val[t]:
                lack_val[t] = v
                lack_k[t] = k
    if hi > rel[0]:
        rel[0] = hi


@numba.njit(cache=True, nogil=True)
def _best_released(j, best, k, by_end, far, ptr, window, first,
                   window_of):  # pragma: no cover - compiled
    """The best released label lacking ``j``'s target (value ``best``,
    release position ``k``), if ``j`` may follow it."""
    i = by_end[k]
    # after the slew horizon every transition is possible, so this check
    # only guards against a structure that dropped some
    if best > 0 and follows(i, j, far, ptr, window, first, window_of):
        return best, i
    return 0.0, -1


@numba.njit(cache=True, nogil=True)
def _best_in_band(j, best, arg, lo_t, hi_t, t, by_end, end_sorted, val,
                  bits, far, ptr, window, first,
                  window_of):  # pragma: no cover
    """Better of ``(best, arg)`` and the labels that ended in
    ``(lo_t, hi_t]`` (within the slew horizon before ``j`` starts),
    checked with the structure."""
    lo = np.searchsorted(end_sorted, lo_t, side="right")
    hi = np.searchsorted(end_sorted, hi_t, side="right")
    byte, bit = t >> 3, np.uint8(1 << (t & 7))
    top, ctop = -np.inf, -1
    for k in range(lo, hi):
        c = by_end[k]
        if (bits[c, byte] & bit) == 0 and val[c] > top and follows(
                c, j, far, ptr, window, first, window_of):
            top, ctop = val[c], c
    if ctop >= 0 and top > best:
        return top, ctop
    return best, arg
