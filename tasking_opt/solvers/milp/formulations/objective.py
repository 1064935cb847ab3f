"""The objectives, as costs on ``x`` (and scenario columns ``y``).

* ``nominal``: reward of the planned targets, ``sum_c r_c x_c`` (the target
  rows make that the reward of distinct targets);
* ``expected``: ``sum_c r_c p_c x_c``;
* ``scenario``: the sample average over the K planning scenarios,
  ``max (1/K) sum_k sum_t r_t y_tk`` with
  ``y_tk <= sum_{c of t, feasible[c, k]} x_c`` and ``0 <= y <= 1``.

With at most one collect per target, ``y_tk`` equals the sum on the right,
and the scenario objective equals the expected one exactly (``p`` *is* the
scenario mean). The model is kept as a check: its optimum must equal the
expected optimum (a test says so).

With backups (``ls.max_per_target > 1``), and for the risk objectives, the
capture model (:class:`CaptureColumns`) is used instead. Scenarios in which
a target's collects have the same feasibility pattern are one column
``y_tg`` with weight ``n_g / K`` (``g`` the group, ``n_g`` its scenarios):
``y_tg <= sum_{c of t feasible in g} x_c``, ``0 <= y_tg <= 1``. On the
1000 m days most targets have one or two patterns, so the model has a few
columns per target instead of K. Then

* ``scenario`` (and ``expected`` with backups): ``max sum_g r_t n_g / K y_tg``;
* ``cvar`` (Rockafellar-Uryasev, level alpha):
  ``max eta - sum_k u_k / (alpha K)`` with
  ``u_k >= eta - R_k``, ``u_k >= 0``, ``R_k = sum_t r_t y_t,g(t,k)``;
* ``mean-risk``: the scenario objective plus ``lambda`` times the cvar one.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ....instance import Instance
from ....transitions import ranges as ranges_
from ...paths.restricted import LocalStructure
from .model import LinearModel

__all__ = ["CaptureColumns", "ScenarioColumns", "scenario_groups",
           "set_objective"]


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


def scenario_groups(
    feasible: NDArray[np.bool_], target: NDArray[np.int64],
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Group each target's scenarios by the feasibility pattern of its
    collects.

    Parameters
    ----------
    feasible
        ``(m, K)`` feasibility of the modelled collects.
    target
        ``(m,)`` target of each (any order).

    Returns
    -------
    group_target : numpy.ndarray
        ``(G,)`` target of each group (ascending).
    scenario_group : numpy.ndarray
        ``(T, K)`` group of target row ``i`` (the ``i``-th distinct target)
        in scenario ``k``.
    representative : numpy.ndarray
        ``(G,)`` a scenario of each group.

    Examples
    --------
    >>> f = np.array([[1, 1, 0], [0, 1, 1], [1, 1, 1]], dtype=bool)
    >>> gt, sg, rep = scenario_groups(f, np.array([0, 0, 1]))
    >>> gt.tolist(), sorted(sg[0].tolist()), sg[1].tolist()
    ([0, 0, 0, 1], [0, 1, 2], [3, 3, 3])
    """
    m, k = feasible.shape
    targets, tloc = np.unique(target, return_inverse=True)
    nt = targets.shape[0]
    # a random 64-bit code per collect; a pattern's hash is the wrapping
    # sum of the codes of its feasible collects (checked exactly below)
    code = np.random.default_rng(12345).integers(
        0, 2**63, size=m, dtype=np.int64).astype(np.uint64)
    h = np.zeros((nt, k), dtype=np.uint64)
    np.add.at(h, tloc, feasible.astype(np.uint64) * code[:, None])
    trow = np.repeat(np.arange(nt), k)
    flat = h.reshape(-1)
    order = np.lexsort((np.tile(np.arange(k), nt), flat, trow))
    key_t, key_h = trow[order], flat[order]
    new = np.ones(order.shape[0], dtype=bool)
    new[1:] = (key_t[1:] != key_t[:-1]) | (key_h[1:] != key_h[:-1])
    gid = np.cumsum(new) - 1
    sg = np.empty(nt * k, dtype=np.int64)
    sg[order] = gid
    sg = sg.reshape(nt, k)
    rep = order[new] % k
    # exact check: every scenario has its group's pattern
    pat = feasible[np.arange(m)[:, None], rep[sg[tloc]]]
    if not np.array_equal(pat, feasible):
        raise AssertionError("scenario pattern hash collision")
    return targets[key_t[new]].astype(np.int64), sg, rep.astype(np.int64)


class CaptureColumns:
    """The capture block (``y`` per target and scenario group, and for the
    risk objectives ``eta`` and ``u``), and its warm-start values."""

    def __init__(self, group_target: NDArray, scenario_group: NDArray,
                 y0: int, eta: int | None, alpha: float) -> None:
        self.group_target = group_target
        self.scenario_group = scenario_group
        self.y0 = y0
        self.eta = eta
        self.alpha = alpha

    def complete(
        self, instance: Instance, ls: LocalStructure, chosen: NDArray,
        v: NDArray,
    ) -> None:
        """Set the capture columns for the plan ``chosen`` (local indices)
        in place (``eta`` at the plan's alpha-quantile, where the
        Rockafellar-Uryasev maximum lies)."""
        chosen = np.asarray(chosen, dtype=np.int64)
        targets = np.unique(ls.target)
        nt, k = self.scenario_group.shape
        cap = np.zeros((nt, k))
        row = np.searchsorted(targets, ls.target[chosen])
        np.add.at(cap, row, instance.feasible[ls.idx[chosen]])
        cap = np.minimum(cap, 1.0)
        ng = self.group_target.shape[0]
        y = np.zeros(ng)
        y[self.scenario_group.reshape(-1)] = cap.reshape(-1)
        v[self.y0: self.y0 + ng] = y
        if self.eta is None:
            return
        rew = instance.targets.reward[targets] @ cap
        j = max(int(np.ceil(self.alpha * k - 1e-9)), 1)
        eta = float(np.sort(rew)[j - 1])
        v[self.eta] = eta
        v[self.eta + 1: self.eta + 1 + k] = np.maximum(eta - rew, 0.0)


def _captures(
    model: LinearModel, instance: Instance, ls: LocalStructure, kind: str,
    alpha: float, risk_weight: float,
) -> CaptureColumns:
    """Add the capture model of ``kind`` (see the module docstring)."""
    k = instance.num_scenarios
    feas = instance.feasible[ls.idx]
    gt, sg, rep = scenario_groups(feas, ls.target)
    targets, tloc = np.unique(ls.target, return_inverse=True)
    nt, ng = targets.shape[0], gt.shape[0]
    gsize = np.bincount(sg.reshape(-1), minlength=ng).astype(float)
    # y_g <= sum of the target's collects feasible in the group's pattern:
    # collect c is in a group of its target when feasible in the group's
    # representative scenario
    gfirst = np.searchsorted(gt, targets)  # first group of each target row
    ngt = np.bincount(np.searchsorted(targets, gt), minlength=nt)
    c_rep = np.repeat(np.arange(ls.size), ngt[tloc])
    g_rep = ranges_(gfirst[tloc], ngt[tloc])
    hit = feas[c_rep, rep[g_rep]]
    cc, gg = c_rep[hit], g_rep[hit]
    live = np.zeros(ng, dtype=bool)
    live[gg] = True
    # a group with no feasible collect is never captured: its column is
    # fixed at 0 (kept, so the scenario rows stay uniform)
    y0 = model.add_columns("y_capture", ng, 0.0, live.astype(float))
    grow = np.arange(ng)
    model.add_rows(
        "capture_link", ng,
        np.concatenate([grow, gg]),
        np.concatenate([y0 + grow, cc]),
        np.concatenate([np.ones(ng), -np.ones(cc.shape[0])]),
        -np.inf, 0.0,
    )
    rg = instance.targets.reward[gt]
    mean_w = 0.0 if kind == "cvar" else 1.0
    risk_w = {"cvar": 1.0, "mean-risk": risk_weight}.get(kind, 0.0)
    eta = None
    cost_y = mean_w * rg * gsize / k
    extra: list[float] = []  # costs of eta and u
    if kind in ("cvar", "mean-risk"):
        total = float(instance.targets.reward[targets].sum())
        eta = model.add_columns("cvar_eta", 1, 0.0, total)
        u0 = model.add_columns("cvar_shortfall", k, 0.0, total)
        # u_k - eta + sum_t r_t y_{t, g(t, k)} >= 0
        kk = np.repeat(np.arange(k)[None, :], nt, axis=0).reshape(-1)
        model.add_rows(
            "cvar_shortfall_row", k,
            np.concatenate([np.arange(k), np.arange(k), kk]),
            np.concatenate([u0 + np.arange(k), np.full(k, eta),
                            y0 + sg.reshape(-1)]),
            np.concatenate([np.ones(k), -np.ones(k),
                            np.repeat(instance.targets.reward[targets], k)]),
            0.0, np.inf,
        )
        extra = [risk_w] + [-risk_w / (alpha * k)] * k
    cost = np.zeros(model.num_cols)
    cost[y0: y0 + ng] = cost_y
    if extra:
        cost[eta: eta + 1 + k] = extra
    model.cost = cost
    return CaptureColumns(gt, sg, y0, eta, alpha)


def set_objective(
    model: LinearModel, instance: Instance, ls: LocalStructure, kind: str,
    alpha: float = 0.1, risk_weight: float = 1.0,
) -> ScenarioColumns | CaptureColumns | None:
    """Put objective ``kind`` on ``model`` (``x`` is its first block).

    Parameters
    ----------
    model, instance, ls
        The model, its instance and the local structure of its collects.
    kind
        ``nominal``, ``expected``, ``scenario``, ``cvar`` or ``mean-risk``.
    alpha, risk_weight
        CVaR level and the weight of CVaR in ``mean-risk``.

    Returns
    -------
    ScenarioColumns, CaptureColumns or None
        The scenario block, for the scenario objectives.
    """
    if kind in ("cvar", "mean-risk") or (
            ls.max_per_target > 1 and kind in ("expected", "scenario")):
        return _captures(model, instance, ls, kind, alpha, risk_weight)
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
