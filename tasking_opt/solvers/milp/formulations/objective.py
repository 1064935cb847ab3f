"""The three objectives, as costs on ``x`` (and scenario columns ``y``).

* ``nominal``: reward of the planned targets, ``sum_c r_c x_c`` (the target
  rows make that the reward of distinct targets);
* ``expected``: ``sum_c r_c p_c x_c``;
* ``scenario``: the sample average over the K planning scenarios,
  ``max (1/K) sum_k sum_t r_t y_tk`` with
  ``y_tk <= sum_{c of t, feasible[c, k]} x_c`` and ``0 <= y <= 1``.

With at most one collect per target, ``y_tk`` equals the sum on the right,
and the scenario objective equals the expected one exactly (``p`` *is* the
scenario mean). The model is kept because it is the one that stays right
when a plan may hold redundant collects of a target, and as a check: its
optimum must equal the expected optimum (a test says so).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ....instance import Instance
from ...paths.restricted import LocalStructure
from .model import LinearModel

__all__ = ["ScenarioColumns", "set_objective"]


class ScenarioColumns:
    """The ``y`` block of the scenario objective, for warm starts."""

    def __init__(self, targets: NDArray, k: int, offset: int) -> None:
        self.targets = targets
        self.k = k
        self.offset = offset

    def complete(
        self, instance: Instance, ls: LocalStructure, chosen: NDArray,
        v: NDArray,
    ) -> None:
        """Set ``y`` for the plan ``chosen`` (local indices) in place."""
        g = ls.idx[np.asarray(chosen, dtype=np.int64)]
        row = np.searchsorted(self.targets, ls.target[chosen])
        feas = instance.feasible[g].astype(float)  # (len, K)
        y = np.zeros((self.targets.shape[0], self.k))
        np.add.at(y, row, feas)
        v[self.offset: self.offset + y.size] = np.minimum(y, 1.0).ravel()


def set_objective(
    model: LinearModel, instance: Instance, ls: LocalStructure, kind: str
) -> ScenarioColumns | None:
    """Put objective ``kind`` on ``model`` (``x`` is its first block).

    Returns
    -------
    ScenarioColumns or None
        The scenario block, when ``kind == "scenario"``.
    """
    r = instance.collect_reward[ls.idx]
    if kind == "nominal":
        model.cost = r.copy()
        return None
    if kind == "expected":
        model.cost = r * instance.p[ls.idx]
        return None
    k = instance.num_scenarios
    targets, tloc = np.unique(ls.target, return_inverse=True)
    nt = targets.shape[0]
    y0 = model.add_columns("y_scenario", nt * k)
    # y[t, k] - sum_{c of t feasible in k} x_c <= 0
    cc, kk = np.nonzero(instance.feasible[ls.idx])
    yrow = np.arange(nt * k)
    model.add_rows(
        "scenario_link", nt * k,
        np.concatenate([yrow, tloc[cc] * k + kk]),
        np.concatenate([y0 + yrow, cc]),
        np.concatenate([np.ones(nt * k), -np.ones(cc.shape[0])]),
        -np.inf, 0.0,
    )
    cost = np.zeros(model.num_cols)
    cost[y0:] = np.repeat(instance.targets.reward[targets], k) / k
    model.cost = cost
    return ScenarioColumns(targets, k, y0)
