"""ng-chain values through each collect: forward, backward and both.

Reduced-cost fixing (:mod:`tasking_opt.solvers.milp.methods.fixing`)
bounds every plan that uses a collect ``a`` by ``f(a) + g(a) - w_a``,
with ``f`` the best relaxed sequence ending at ``a`` and ``g`` the best
starting there. With the plain chains of :mod:`.values` the two halves
may take a target many times, and at the duals of column generation
(:mod:`.colgen`, priced by ng chains) that bound lies far above the
master's (445 against 336.7 on a dense 1,412-collect day): it fixes
nothing. Here both halves are ng chains (:mod:`.ngchains`), so ``g`` is
the ng DP's own value per collect and ``f`` the same DP on the day
*run backwards in time*: collect ``a`` followed by ``b`` becomes ``b``
followed by ``a`` (start ``-end``, end ``-start``, the lines of sight
swapped; the slew angle between two lines of sight is symmetric). The
reversed day's transition structure is built by the engine's own
:func:`~tasking_opt.engine.agility.build_transitions`; a feasible
sequence ending at ``a`` is a feasible sequence starting at ``a`` on
that day, so ``f`` bounds it. Every feasible plan through ``a`` is
such a pair of halves, and the bound holds for any labels and memory.

The reversed day is built only where it is exact: one satellite (a
fleet's chain clock joins the satellites' days, each with its own
slew), and no transition dropped by the structure's build (a missing
transition could lower ``f`` below a feasible prefix).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ...engine.agility import build_transitions
from ...instance import Instance
from .chains import ChainStructure
from .ngchains import LABELS, MEMORY, NgChains

__all__ = ["NgPathValues"]


class NgPathValues:
    """ng-chain values ending at and starting at every collect.

    Parameters
    ----------
    forward
        The day's ng chains (values are chains *starting* at a collect).
    backward
        The reversed day's ng chains.
    order
        ``(m,)`` collect of the day at each index of the reversed day.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> pv = NgPathValues.of_instance(chain_instance(3))
    >>> f, g, best = pv.values(np.ones(3))
    >>> f.tolist(), g.tolist(), best
    ([1.0, 2.0, 3.0], [3.0, 2.0, 1.0], 3.0)
    """

    def __init__(self, forward: NgChains, backward: NgChains,
                 order: NDArray[np.int64]) -> None:
        self.forward = forward
        self.backward = backward
        self.order = np.asarray(order, dtype=np.int64)

    @classmethod
    def of_instance(cls, instance: Instance, labels: int = LABELS,
                    memory: int = MEMORY) -> NgPathValues | None:
        """Over all collects of a one-satellite ``instance``; None for a
        fleet or where the reversed day's structure would not be exact
        (see the module docstring)."""
        if instance.num_satellites != 1:
            return None
        c = instance.collects
        tgt = c.target.astype(np.int64)
        m = instance.num_collects
        nw = int(c.window.max()) + 1 if m else 0
        # windows of the reversed day sorted by their start there (minus
        # the last end here), collects reversed within each window
        last_end = np.full(nw, -np.inf)
        np.maximum.at(last_end, c.window, c.end)
        rank = np.empty(nw, dtype=np.int64)
        rank[np.argsort(-last_end, kind="stable")] = np.arange(nw)
        order = np.lexsort((-c.start, rank[c.window])).astype(np.int64)
        start = -c.end[order]
        trans, dropped = build_transitions(
            rank[c.window][order], start, -c.start[order], c.los_end[order],
            c.los_start[order], instance.slew, nw)
        if dropped:
            return None
        cs = ChainStructure.from_transitions(trans, start, tgt[order])
        backward = NgChains(cs, start, tgt[order], labels, memory)
        forward = NgChains.of_instance(instance, labels=labels,
                                       memory=memory)
        return cls(forward, backward, order)

    def values(self, weights: NDArray[np.floating]) -> tuple[
            NDArray[np.float64], NDArray[np.float64], float]:
        """``f``, ``g`` and the longest chain's value (``>= 0``).

        Parameters
        ----------
        weights
            ``(m,)`` collect weights, any sign.

        Returns
        -------
        f, g, best
            ``f[a]`` bounds every feasible sequence ending at ``a``,
            ``g[a]`` every one starting there (both count ``w_a``);
            ``best`` is the forward DP's longest chain.
        """
        w = np.asarray(weights, dtype=np.float64)
        g = self.forward.values(w)
        f = np.empty_like(g)
        f[self.order] = self.backward.values(w[self.order])
        best = max(float(g.max()), 0.0) if g.size else 0.0
        return f, g, best

    def upper_bounds(
        self, weights: NDArray[np.floating], target: NDArray[np.integer],
        lam: NDArray[np.floating],
    ) -> tuple[NDArray[np.float64], float]:
        """``UB(a)``, a bound on every plan that uses collect ``a``, and
        ``L(lam)``, one on every plan, for multipliers ``lam >= 0`` on the
        one-collect-per-target rows (as
        :func:`~tasking_opt.solvers.milp.methods.fixing.collect_upper_bounds`
        for plain chains), each at most ``L``."""
        lam = np.asarray(lam, dtype=np.float64)
        wr = np.asarray(weights, dtype=np.float64) - lam[target]
        f, g, best = self.values(wr)
        s = float(lam.sum())
        # the halves join without their memories: a bound through a
        # collect can lie above L, which bounds those plans too
        return np.minimum(f + g - wr, best) + s, best + s
