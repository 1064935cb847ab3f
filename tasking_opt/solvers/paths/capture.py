"""A Lagrangian bound of the capture model: the scenario mean with backups.

With backup collects a target earns its reward ``r_t`` once in each
planning scenario ``k`` where one of its planned collects is feasible
(``f_ck = 1``), so a plan ``x`` of the collects ``C`` is worth

    max  (1/K) sum_{t,k} r_t y_tk   s.t.  y_tk <= sum_{c in t} f_ck x_c,
                                          0 <= y_tk <= 1,  x a plan.

Dualising the capture rows with ``mu_tk >= 0`` leaves two problems apart:

    L(mu) = sum_{t,k} max(0, r_t / K - mu_tk)
            + max_path sum_c x_c v_c,     v_c = sum_k mu_{t(c)k} f_ck,

a separable one in ``y`` and a longest path with collect weights
``v >= 0`` (the no-return chain of :class:`~.values.PathValues`: a plan
holds at most one collect per window, so it never returns into one). Each
``L(mu)`` bounds every plan of ``C`` (weak duality); at ``mu = r / K``
it is the longest path with each collect at its expected reward, every
backup counted in full, and the subgradient steps take the backups'
double counting out. The least ``L`` is the capture model's LP bound over
the path polytope: what the components too big for a capture MILP in the
time get instead of their everything-captured cap.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...instance import Instance
from ..base import Timer
from .values import PathValues

__all__ = ["CaptureDual", "capture_dual"]

#: Steps without a better bound before the step size halves, and the
#: smallest step size tried.
PATIENCE = 10
MIN_THETA = 1e-4


@dataclass
class CaptureDual:
    """Where the capture model's subgradient stopped.

    Attributes
    ----------
    bound
        Least ``L(mu)`` seen: no plan of the collects is worth more.
    iterations
        Longest-path passes.
    """

    bound: float
    iterations: int


def capture_dual(
    instance: Instance,
    collects: NDArray[np.int64] | None = None,
    lower: float = 0.0,
    time_limit: float = math.inf,
    iterations: int = 2000,
) -> CaptureDual:
    """Subgradient steps on ``L(mu)`` for the plans of ``collects``.

    Parameters
    ----------
    instance
        The day (its ``feasible`` matrix holds the planning scenarios).
    collects
        Sorted collect indices (default: all): a conflict component.
    lower
        A plan's value there (the Polyak steps aim at it; the steps stop
        once the bound meets it).
    time_limit
        Seconds.
    iterations
        Most longest-path passes.

    Returns
    -------
    CaptureDual
        The least bound and the passes made.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> inst = chain_instance(3)
    >>> dual = capture_dual(inst)
    >>> round(dual.bound, 6) == round(float(
    ...     (inst.targets.reward[inst.collects.target] * inst.p).sum()), 6)
    True
    """
    timer = Timer(time_limit)
    idx = (np.arange(instance.num_collects, dtype=np.int64)
           if collects is None else np.asarray(collects, dtype=np.int64))
    if idx.size == 0:
        return CaptureDual(0.0, 0)
    feas = np.asarray(instance.feasible[idx], dtype=np.float64)  # (m, K)
    ts, tl = np.unique(instance.collects.target[idx], return_inverse=True)
    k = feas.shape[1]
    share = (np.asarray(instance.targets.reward, dtype=np.float64)[ts]
             [:, None] * np.full((1, k), 1.0 / k))  # r_t / K
    pv = PathValues(instance, idx)
    mu = share.copy()
    best, theta, stall, its = math.inf, 1.0, 0, 0
    while its < iterations and not timer.expired():
        v = np.einsum("ck,ck->c", feas, mu[tl])
        value, path = pv.best_path(v)
        its += 1
        bound = float(np.maximum(share - mu, 0.0).sum()) + float(value)
        if bound < best:
            best, stall = bound, 0
        else:
            stall += 1
            if stall >= PATIENCE:
                theta, stall = theta / 2, 0
        if best <= lower + 1e-9 * max(1.0, abs(lower)) or theta < MIN_THETA:
            break
        p = np.asarray(path, dtype=np.int64)
        cover = np.zeros_like(mu)
        np.add.at(cover, tl[p], feas[p])
        g = cover - (share > mu)
        norm = float((g * g).sum())
        if norm == 0.0:
            break  # mu is optimal: every capture row is tight
        mu = np.maximum(mu - theta * (bound - lower) / norm * g, 0.0)
    return CaptureDual(best, its)
