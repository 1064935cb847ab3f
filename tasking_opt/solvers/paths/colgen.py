"""Column generation on the Lagrangian dual of the target rows.

The subgradient loop (:mod:`.lagrangian`) gives bounds ``L(lam)`` but no
word on how far its best one is from ``min L``. Dantzig-Wolfe over the
day's *blocks* does: the restricted master LP

    max sum_p v_p x_p   s.t.  sum_{p in block b} x_p <= 1   (each block),
                              sum_p a_tp x_p <= 1           (each target),

over the paths found so far (``a_tp``: the path's collects of target
``t``) is at most ``min L`` (it is the LP of fewer columns), and each
pricing pass, one longest path for the weights ``w_c - lam_t(c)``, gives
the bound ``L(lam)`` itself. So ``lp <= min L <= bound`` at every step,
and the loop stops when the two meet: the Lagrangian dual is then solved,
and a bound below it needs another relaxation, not more steps.

Blocks are the day's exact cuts: index ``i`` where every collect before
it may be followed by every collect from it on (``far[a] <= i`` for all
``a < i``: a gap in the passes longer than any slew, or a satellite's
end in a fleet's chain). A path of the day is then the concatenation of
one path per block, so one pass prices every block at once, and the
master mixes the blocks' columns freely, which speeds convergence.

The certificate needs pricing that returns the relaxation's exact
maximum by a path inside it, as the no-return chain does. The ng chain
(:class:`~.ngchains.NgChains`) keeps a bound (its catch-all labels cover
every chain they dropped), but a path read back through a catch-all can
lie outside the relaxation, so there the master LP may end slightly
above ``min L``: the bound still holds, the LP is an estimate.

Pricing is at the stabilised point ``alpha center + (1 - alpha) lam_LP``
(Wentges smoothing, ``center`` the multipliers of the best bound, warm
started from the subgradient's); where that point's path prices out no
column the smoothing is halved until it does or the point is the LP's
own duals (then the LP is optimal: ``lp = min L``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import highspy
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...instance import Instance
from ..base import Timer, run_on_own_thread
from .lagrangian import PathFn, subgradient

__all__ = ["DualCertificate", "PathRecorder", "column_generation",
           "exact_blocks", "seeded_column_generation"]

#: Relative tolerance of the stopping test ``bound - lp``.
GAP_TOL = 1e-7
#: A column enters when its reduced cost is above this.
REDUCED_TOL = 1e-9
#: Share of the time limit :func:`seeded_column_generation` gives the
#: subgradient steps whose paths are the master's first columns.
SEED_SHARE = 0.2


def exact_blocks(instance: Instance) -> NDArray[np.int64]:
    """``(num_collects,)`` block of each collect: the day cut where every
    collect before a cut may be followed by every collect after it.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> exact_blocks(chain_instance(3)).tolist()
    [0, 0, 0]
    """
    far = np.asarray(instance.transitions.far, dtype=np.int64)
    m = far.shape[0]
    out = np.zeros(m, dtype=np.int64)
    if m > 1:
        reach = np.maximum.accumulate(far)[:-1]
        cut = reach <= np.arange(1, m)
        out[1:] = np.cumsum(cut)
    return out


@dataclass
class DualCertificate:
    """Where column generation left the Lagrangian dual.

    Attributes
    ----------
    bound
        Least ``L(lam)`` seen (an upper bound on every feasible plan).
    lam
        Its multipliers.
    lp
        Value of the last restricted master LP (at most ``min L``).
    iterations
        Pricing passes.
    columns
        Block paths in the master.
    converged
        ``bound - lp`` within :data:`GAP_TOL`: ``bound`` is ``min L``.
    collects
        The collects of the master's columns (sorted): a restricted MILP
        over them (price-and-branch on collects) finds good plans, since
        near ``min L`` the columns are near-optimal paths.
    """

    bound: float
    lam: NDArray[np.float64]
    lp: float
    iterations: int
    columns: int
    converged: bool
    collects: NDArray[np.int64] = field(
        default_factory=lambda: np.zeros(0, dtype=np.int64))


class _Master:
    """The restricted master LP (HiGHS, warm-started after each column)."""

    def __init__(self, num_targets: int, num_blocks: int,
                 target: NDArray[np.int64], block: NDArray[np.int64],
                 w: NDArray[np.float64]) -> None:
        self.nt, self.target, self.block, self.w = (
            num_targets, target, block, w)
        self.h = highspy.Highs()
        self.h.setOptionValue("output_flag", False)
        self.h.setOptionValue("threads", 1)
        self.h.changeObjectiveSense(highspy.ObjSense.kMaximize)
        rows = num_targets + num_blocks
        self.h.addRows(rows, np.full(rows, -highspy.kHighsInf),
                       np.ones(rows), 0, np.zeros(0, np.int32),
                       np.zeros(0, np.int32), np.zeros(0))
        self.seen: set[bytes] = set()
        self.parts: list[NDArray[np.int64]] = []

    def add(self, path: ArrayLike) -> int:
        """Add each block's part of ``path`` not yet a column; returns how
        many were added."""
        p = np.asarray(path, dtype=np.int64)
        if p.size == 0:
            return 0
        b = self.block[p]
        cut = np.flatnonzero(np.diff(b)) + 1
        added = 0
        for part in np.split(p, cut):
            key = part.tobytes() + int(self.block[part[0]]).to_bytes(8, "little")
            if key in self.seen:
                continue
            self.seen.add(key)
            t, count = np.unique(self.target[part], return_counts=True)
            idx = np.concatenate([[self.nt + self.block[part[0]]], t])
            self.h.addCol(float(self.w[part].sum()), 0.0, highspy.kHighsInf,
                          idx.shape[0], idx.astype(np.int32),
                          np.concatenate([[1.0], count]).astype(np.float64))
            self.parts.append(part)
            added += 1
        return added

    def prices_out(self, path: NDArray[np.int64], lam: NDArray[np.float64],
                   mu: NDArray[np.float64]) -> bool:
        """Some block's part of ``path`` has a positive reduced cost at
        the LP's duals ``(lam, mu)``."""
        p = np.asarray(path, dtype=np.int64)
        if p.size == 0:
            return False
        b = self.block[p]
        per = np.bincount(b, weights=self.w[p] - lam[self.target[p]],
                          minlength=mu.shape[0])
        hit = np.unique(b)
        return bool((per[hit] - mu[hit] > REDUCED_TOL).any())

    def solve(self) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
        """LP value, target duals and block duals (both ``>= 0``)."""
        run_on_own_thread(self.h)
        dual = np.abs(np.asarray(self.h.getSolution().row_dual))
        value = float(self.h.getInfo().objective_function_value)
        return value, dual[:self.nt], dual[self.nt:]


def column_generation(
    best_path: PathFn,
    w: NDArray[np.float64],
    target: NDArray[np.int64],
    num_targets: int,
    block: NDArray[np.int64],
    lam0: NDArray[np.float64],
    paths0: list[NDArray[np.int64]] | None = None,
    time_limit: float = math.inf,
    alpha: float = 0.5,
    max_iterations: int = 100_000,
) -> DualCertificate:
    """Column generation on ``min L`` from the multipliers ``lam0``.

    Parameters
    ----------
    best_path
        Longest path of the relaxation for collect weights (its value
        must be the relaxation's exact maximum, so that ``L`` bounds).
    w
        ``(m,)`` collect weights.
    target
        ``(m,)`` target of each collect, ``0..num_targets-1``.
    num_targets
        Number of targets.
    block
        ``(m,)`` block of each collect (:func:`exact_blocks`: paths split
        into blocks with no loss).
    lam0
        Starting multipliers (the subgradient's best).
    paths0
        Paths already known (the subgradient's), the master's first
        columns.
    time_limit
        Seconds.
    alpha
        Wentges smoothing towards the best multipliers, in ``[0, 1)``.
    max_iterations
        Most pricing passes.

    Returns
    -------
    DualCertificate
        Best bound, its multipliers, the last LP value, whether the two
        met, and the collects of the columns.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> from tasking_opt.solvers.paths.values import PathValues
    >>> inst = chain_instance(3)
    >>> tgt = inst.collects.target.astype(np.int64)
    >>> cert = column_generation(PathValues(inst).best_path, np.ones(3), tgt,
    ...                          inst.num_targets, exact_blocks(inst),
    ...                          np.ones(inst.num_targets))
    >>> cert.bound, cert.lp, cert.converged
    (3.0, 3.0, True)
    """
    timer = Timer(time_limit)
    w = np.asarray(w, dtype=np.float64)
    nb = int(block.max()) + 1 if block.size else 1
    master = _Master(num_targets, nb, target, block, w)
    for p in paths0 or ():
        master.add(p)
    dual = _Dual(best_path, w, target, lam0)
    master.add(dual.price(dual.center))
    lp = -math.inf
    while dual.passes < max_iterations and not timer.expired():
        lp, lam_lp, mu = master.solve()
        if _met(dual.best, lp) or not _smoothed_column(
                master, dual, lam_lp, mu, alpha, timer):
            # no column at the LP's own duals: L there is the LP's dual
            # value, so the bound met lp (or the clock ran out)
            break
    used = (np.unique(np.concatenate(master.parts)) if master.parts
            else np.zeros(0, dtype=np.int64))
    return DualCertificate(dual.best, dual.center, lp, dual.passes,
                           len(master.seen), _met(dual.best, lp), used)


class _Dual:
    """The pricing passes: the least ``L`` seen and its multipliers."""

    def __init__(self, best_path: PathFn, w: NDArray[np.float64],
                 target: NDArray[np.int64], lam0: NDArray[np.float64]
                 ) -> None:
        self.best_path, self.w, self.target = best_path, w, target
        self.center = np.asarray(lam0, dtype=np.float64).copy()
        self.best, self.passes = math.inf, 0

    def price(self, lam: NDArray[np.float64]) -> ArrayLike:
        """The relaxation's best path at ``lam``, keeping ``L(lam)`` where
        it is the least so far."""
        value, path = self.best_path(self.w - lam[self.target])
        self.passes += 1
        bound = float(lam.sum() + value)
        if bound < self.best:
            self.best, self.center = bound, lam
        return path


def _smoothed_column(master: _Master, dual: _Dual,
                     lam_lp: NDArray[np.float64], mu: NDArray[np.float64],
                     alpha: float, timer: Timer) -> int:
    """Price at ``alpha center + (1 - alpha) lam_LP``, halving ``alpha``
    (to 0: the LP's own duals) until a path prices out; the columns it
    added (0: none at the LP's duals, or the clock ran out)."""
    a = alpha
    while True:
        path = dual.price(a * dual.center + (1.0 - a) * lam_lp)
        added = master.add(path) if master.prices_out(path, lam_lp,
                                                      mu) else 0
        if added or a == 0.0 or timer.expired():
            return added
        a = 0.0 if a < 0.05 else a / 2


def _met(bound: float, lp: float) -> bool:
    """The bound meets the master LP within :data:`GAP_TOL`."""
    return bound - lp <= GAP_TOL * max(1.0, abs(bound))


class PathRecorder:
    """A relaxation's path solver that keeps every path it returns."""

    def __init__(self, paths: PathFn) -> None:
        self._paths = paths
        self.paths: list[NDArray[np.int64]] = []

    def best_path(self, x: NDArray[np.float64]
                  ) -> tuple[float, NDArray[np.int64]]:
        value, path = self._paths(x)
        out = np.asarray(path, dtype=np.int64)
        self.paths.append(out)
        return value, out


def seeded_column_generation(
    best_path: PathFn,
    w: NDArray[np.float64],
    target: NDArray[np.int64],
    num_targets: int,
    block: NDArray[np.int64],
    lam0: NDArray[np.float64],
    plan: ArrayLike,
    time_limit: float,
    seed_share: float = SEED_SHARE,
) -> tuple[DualCertificate, int]:
    """Subgradient steps from ``lam0`` whose paths seed the master, then
    :func:`column_generation` from their best multipliers.

    A master of one column prices far from ``min L``: the paths of a few
    dozen Polyak steps (aimed at ``plan``'s value) and ``plan`` itself
    give it a start near the optimum.

    Parameters
    ----------
    best_path, w, target, num_targets, block, lam0
        As for :func:`column_generation`.
    plan
        A feasible plan (collect indices): a first column and the steps'
        target.
    time_limit
        Seconds for both stages (``seed_share`` of it for the steps).
    seed_share
        Share of ``time_limit`` for the steps.

    Returns
    -------
    certificate, steps
        The certificate (its bound at most the steps' best one) and how
        many subgradient steps seeded it.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> from tasking_opt.solvers.paths.values import PathValues
    >>> inst = chain_instance(3)
    >>> tgt = inst.collects.target.astype(np.int64)
    >>> cert, _ = seeded_column_generation(
    ...     PathValues(inst).best_path, np.ones(3), tgt, inst.num_targets,
    ...     exact_blocks(inst), np.ones(inst.num_targets), [0, 1, 2], 5.0)
    >>> cert.bound, cert.converged
    (3.0, True)
    """
    timer = Timer(time_limit)
    w = np.asarray(w, dtype=np.float64)
    p = np.asarray(plan, dtype=np.int64)
    rec = PathRecorder(best_path)
    seed = subgradient(
        rec, w, target, num_targets, float(w[p].sum()) if p.size else 0.0,
        iterations=100_000, lam0=lam0, theta=0.5, patience=10,
        time_limit=seed_share * timer.remaining)
    start = np.asarray(lam0, dtype=np.float64)
    if math.isfinite(seed.bound):
        start = seed.lam
    cert = column_generation(rec.best_path, w, target, num_targets, block,
                             start, [p, *rec.paths],
                             time_limit=timer.remaining)
    return cert, seed.iterations
