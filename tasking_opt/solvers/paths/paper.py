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
    n, nt = instance.num_collects, instance.num_targets
    if n == 0:
        return 0.0, []
    need = n * ((nt + 7) // 8) + n * nt
    if need > max_memory:
        raise SolverError(
            f"graph method 'paper' needs {need / 1e9:.1f} GB for "
            f"the visited-target sets of {n} collects x {nt} targets "
            f"(limit {max_memory / 1e9:.1f} GB); use method='lagrangian'"
        )
    lab = _Labels(instance, weights)
    for j in np.argsort(instance.collects.start, kind="stable").tolist():
        lab.release(int(lab.release_at[j]))
        best, arg = lab.best_released(j)
        best, arg = lab.best_in_band(j, best, arg)
        lab.set(j, best, arg)
    return lab.best_path()


class _Labels:
    """One label per collect: value, predecessor and the path's targets.

    Path target sets are rows of a packed bit matrix ``bits``; the
    released labels' sets are also columns of ``has_t`` (target x release
    order), a contiguous row per target, so that "best released label
    lacking t" is one masked argmax.
    """

    def __init__(self, instance: Instance, weights: NDArray[np.float64]):
        c = instance.collects
        n, nt = instance.num_collects, instance.num_targets
        self.nt = nt
        self.bits = np.zeros((n, (nt + 7) // 8), dtype=np.uint8)
        self.has_t = np.zeros((nt, n), dtype=bool)
        tgt = c.target.astype(np.int64)
        self.byte = (tgt >> 3).tolist()
        self.mask = np.left_shift(1, tgt & 7).astype(np.uint8).tolist()
        self.tgt = tgt.tolist()
        self.w = np.asarray(weights, dtype=float).tolist()
        self.start = c.start
        self.horizon = instance.slew.horizon
        self.far = instance.transitions.far
        self.may_follow = instance.transitions.may_follow
        self.by_end = np.argsort(c.end, kind="stable")
        self.end_sorted = c.end[self.by_end]
        # how many labels are released before each collect starts
        self.release_at = np.searchsorted(
            self.end_sorted + self.horizon, c.start, side="right")
        self.val = np.zeros(n)
        self.pred = np.full(n, -1, dtype=np.int64)
        self.rel_val = np.full(n, -np.inf)  # values in release order
        self.rel = 0

    def release(self, hi: int) -> None:
        """Release the labels of the first ``hi`` collects by end."""
        rel = self.rel
        if hi <= rel:
            return
        ids = self.by_end[rel:hi]
        self.rel_val[rel:hi] = self.val[ids]
        for k, i in enumerate(ids.tolist(), start=rel):
            self.has_t[_targets(self.bits[i], self.nt), k] = True
        self.rel = hi

    def best_released(self, j: int) -> tuple[float, int]:
        """The best released label whose path lacks ``j``'s target."""
        rel = self.rel
        if not rel:
            return 0.0, -1
        masked = np.where(self.has_t[self.tgt[j], :rel], -np.inf,
                          self.rel_val[:rel])
        k = int(np.argmax(masked))
        i = int(self.by_end[k])
        # after the slew horizon every transition is possible, so this
        # check only guards against a structure that dropped some
        if masked[k] > 0 and (j >= self.far[i] or bool(self.may_follow(i, j))):
            return float(masked[k]), i
        return 0.0, -1

    def best_in_band(self, j: int, best: float, arg: int) -> tuple[float, int]:
        """Better of ``(best, arg)`` and the labels that ended within the
        slew horizon before ``j`` starts (checked with the structure)."""
        sj = float(self.start[j])
        lo = int(np.searchsorted(self.end_sorted, sj - self.horizon,
                                 side="right"))
        hi = int(np.searchsorted(self.end_sorted, sj, side="right"))
        if hi <= lo:
            return best, arg
        cand = self.by_end[lo:hi]
        cand = cand[(self.bits[cand, self.byte[j]] & self.mask[j]) == 0]
        if cand.size:
            cand = cand[self.may_follow(cand, j)]
            if cand.size:
                k = int(np.argmax(self.val[cand]))
                if self.val[cand[k]] > best:
                    return float(self.val[cand[k]]), int(cand[k])
        return best, arg

    def set(self, j: int, best: float, arg: int) -> None:
        """Label ``j``: its value, predecessor and path targets."""
        self.val[j] = self.w[j] + best
        self.pred[j] = arg
        if arg >= 0:
            self.bits[j] = self.bits[arg]
        self.bits[j, self.byte[j]] |= self.mask[j]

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


def _targets(row: NDArray[np.uint8], nt: int) -> NDArray[np.int64]:
    """Target indices set in one packed bit row."""
    return np.flatnonzero(np.unpackbits(row, bitorder="little")[:nt])
