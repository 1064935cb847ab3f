"""Calibration of p(collect): does the share of planning scenarios in which
a collect is feasible predict the share of held-out scenarios in which it
is?

* :func:`reliability` -- the reliability diagram as a table: collects
  binned by predicted p, per bin the mean p, the observed share of feasible
  (collect, evaluation scenario) cells, the counts, a 95 % Wilson binomial
  interval and a 95 % interval over scenarios (the scenarios, not the
  cells, are the independent draws);
* :func:`brier_score` -- the mean of ``(p - feasible)^2`` over collects and
  evaluation scenarios, with Murphy's reliability / resolution /
  uncertainty decomposition on the same bins;
* :func:`compare_p` -- two estimates of p for the same collects (Monte
  Carlo against the linearised ensemble);
* :func:`calibration` -- all of it for one instance and its evaluation
  set; :func:`reliability_figure` draws the diagram.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InvalidInstanceError
from ..instance import EvaluationSet, Instance
from ..io import atomic_write

__all__ = [
    "Brier",
    "Calibration",
    "Reliability",
    "bin_edges",
    "brier_by_scenario",
    "brier_difference",
    "brier_score",
    "calibration",
    "compare_p",
    "reliability",
    "reliability_figure",
]

#: two-sided 95 % normal quantile
Z95 = 1.959963984540054


def bin_edges(bins: int | ArrayLike = 10) -> NDArray[np.float64]:
    """Bin edges of predicted p.

    Parameters
    ----------
    bins
        An integer ``B``: bins of width ``1/B`` centred on the multiples of
        ``1/B`` (0, 0.1, ..., 1 for ``B = 10``, i.e. ``B + 1`` bins, the
        end ones half inside [0, 1]), so that p from ``B`` scenarios, which
        takes only those values, gives each value a bin of its own; or the
        edges themselves, increasing.

    Examples
    --------
    >>> bin_edges(2).tolist()
    [-0.25, 0.25, 0.75, 1.25]
    """
    if np.ndim(bins) == 0:
        b = int(bins)  # type: ignore[arg-type]
        if b < 1:
            raise ValueError(f"bins must be >= 1, got {b}")
        return (np.arange(b + 2) - 0.5) / b
    edges = np.asarray(bins, dtype=np.float64)
    if edges.ndim != 1 or edges.size < 2 or (np.diff(edges) <= 0).any():
        raise ValueError("bin edges must be an increasing 1-D sequence of "
                         "at least two numbers")
    return edges


def _bin_index(p: NDArray, edges: NDArray) -> NDArray[np.intp]:
    # p = j/K and an edge i/B that are equal in exact arithmetic can differ
    # by an ulp; the nudge keeps such a p in the bin above the edge
    idx = np.searchsorted(edges, p + 1e-12, side="right") - 1
    return np.clip(idx, 0, edges.size - 2)


def _check(p: ArrayLike, feasible: ArrayLike) -> tuple[NDArray, NDArray]:
    p = np.asarray(p, dtype=np.float64)
    f = np.asarray(feasible)
    if p.ndim != 1:
        raise InvalidInstanceError("p", "must be one value per collect")
    if f.ndim != 2 or f.shape[0] != p.size:
        raise InvalidInstanceError(
            "scenarios.feasible",
            f"must be (collects, scenarios) = ({p.size}, M), got "
            f"{f.shape}")
    if f.shape[1] < 1:
        raise InvalidInstanceError("scenarios.feasible",
                                   "needs at least one scenario column")
    if p.size and (np.isnan(p).any() or p.min() < 0 or p.max() > 1):
        raise InvalidInstanceError("p", "must lie in [0, 1]")
    return p, f.astype(bool, copy=False)


def wilson_interval(k: ArrayLike, n: ArrayLike, z: float = Z95
                    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Wilson score interval of a binomial share ``k / n`` (NaN if n = 0).

    Examples
    --------
    >>> lo, hi = wilson_interval(5, 10)
    >>> round(float(lo), 4), round(float(hi), 4)
    (0.2366, 0.7634)
    """
    k = np.asarray(k, dtype=np.float64)
    n = np.asarray(n, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        phat = k / n
        den = 1.0 + z * z / n
        centre = (phat + z * z / (2 * n)) / den
        half = z * np.sqrt(phat * (1 - phat) / n + z * z / (4 * n * n)) / den
    return centre - half, centre + half


@dataclass(frozen=True)
class Reliability:
    """A reliability diagram as a table, one entry per bin.

    Attributes
    ----------
    edges
        ``(B + 1,)`` bin edges of predicted p.
    collects
        ``(B,)`` collects whose p falls in the bin.
    cells
        ``(B,)`` (collect, evaluation scenario) cells: ``collects * M``.
    feasible
        ``(B,)`` of those cells, how many are feasible.
    mean_p
        ``(B,)`` mean predicted p in the bin (NaN if empty).
    observed
        ``(B,)`` share of the bin's cells that are feasible (NaN if empty).
    wilson_low, wilson_high
        95 % Wilson interval of ``observed``, cells taken as independent.
    scenario_low, scenario_high
        95 % normal interval from the spread over evaluation scenarios of
        the bin's per-scenario share (cells of one scenario share an orbit,
        so this one is the honest width when a bin has many collects).
    num_scenarios
        M.
    """

    edges: NDArray[np.float64]
    collects: NDArray[np.int64]
    cells: NDArray[np.int64]
    feasible: NDArray[np.int64]
    mean_p: NDArray[np.float64]
    observed: NDArray[np.float64]
    wilson_low: NDArray[np.float64]
    wilson_high: NDArray[np.float64]
    scenario_low: NDArray[np.float64]
    scenario_high: NDArray[np.float64]
    num_scenarios: int

    def rows(self) -> list[dict[str, Any]]:
        """One dict per non-empty bin (for CSV and Markdown)."""
        out = []
        for i in np.flatnonzero(self.collects):
            out.append({
                "bin_low": max(0.0, float(self.edges[i])),
                "bin_high": min(1.0, float(self.edges[i + 1])),
                "collects": int(self.collects[i]),
                "cells": int(self.cells[i]),
                "mean_p": float(self.mean_p[i]),
                "observed": float(self.observed[i]),
                "wilson_low": float(self.wilson_low[i]),
                "wilson_high": float(self.wilson_high[i]),
                "scenario_low": float(self.scenario_low[i]),
                "scenario_high": float(self.scenario_high[i]),
            })
        return out


def reliability(p: ArrayLike, feasible_eval: ArrayLike,
                bins: int | ArrayLike = 10) -> Reliability:
    """Reliability table of predicted ``p`` against evaluation scenarios.

    Parameters
    ----------
    p
        ``(n,)`` predicted feasibility probability of each collect.
    feasible_eval
        ``(n, M)`` bool: collect feasible in evaluation scenario m.
    bins
        See :func:`bin_edges` (default: width 0.1, centred on 0, 0.1 ... 1).

    Returns
    -------
    Reliability

    Examples
    --------
    >>> r = reliability([0.0, 1.0, 1.0], [[0, 0], [1, 1], [1, 0]], bins=1)
    >>> r.collects.tolist(), r.observed.tolist()
    ([1, 2], [0.0, 0.75])
    """
    p, f = _check(p, feasible_eval)
    edges = bin_edges(bins)
    nb, m = edges.size - 1, f.shape[1]
    b = _bin_index(p, edges)
    collects = np.bincount(b, minlength=nb)
    row_feasible = f.sum(axis=1)
    feas = np.bincount(b, weights=row_feasible, minlength=nb)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_p = np.bincount(b, weights=p, minlength=nb) / collects
        observed = feas / (collects * m)
    # per-scenario shares of each bin: the scenarios are the independent
    # draws, the cells of one scenario are not
    per_scenario = np.zeros((nb, m))
    np.add.at(per_scenario, b, f)
    sd = np.full(nb, np.nan)
    full = collects > 0
    if m > 1:
        shares = per_scenario[full] / collects[full, None]
        sd[full] = shares.std(axis=1, ddof=1)
    se = sd / np.sqrt(m)
    wl, wh = wilson_interval(feas, collects * m)
    return Reliability(
        edges=edges, collects=collects.astype(np.int64),
        cells=(collects * m).astype(np.int64), feasible=feas.astype(np.int64),
        mean_p=mean_p, observed=observed, wilson_low=wl, wilson_high=wh,
        scenario_low=np.clip(observed - Z95 * se, 0, 1),
        scenario_high=np.clip(observed + Z95 * se, 0, 1), num_scenarios=m)


@dataclass(frozen=True)
class Brier:
    """The Brier score and its decomposition on the reliability bins.

    ``score = reliability - resolution + uncertainty + within_bin``; the
    last term is zero when p is constant within each bin (p from K
    scenarios on bins of width 1/K, :func:`bin_edges`).

    Attributes
    ----------
    score
        Mean of ``(p - feasible)^2`` over collects and evaluation scenarios.
    reliability
        ``sum_b n_b (mean_p_b - observed_b)^2 / n``: 0 for a calibrated p.
    resolution
        ``sum_b n_b (observed_b - base_rate)^2 / n``: larger is sharper.
    uncertainty
        ``base_rate (1 - base_rate)``: the score of always predicting the
        base rate.
    within_bin
        The rest (from the spread of p inside the bins).
    base_rate
        Share of all cells that are feasible.
    cells
        ``n * M``.
    """

    score: float
    reliability: float
    resolution: float
    uncertainty: float
    within_bin: float
    base_rate: float
    cells: int

    def as_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in self.__dict__.items()}


def brier_score(p: ArrayLike, feasible_eval: ArrayLike,
                bins: int | ArrayLike = 10) -> Brier:
    """Brier score of predicted ``p`` against the evaluation scenarios.

    Parameters
    ----------
    p, feasible_eval, bins
        As for :func:`reliability`.

    Examples
    --------
    >>> b = brier_score([0.5, 1.0], [[1, 0], [1, 1]])
    >>> b.score, b.reliability, b.uncertainty
    (0.125, 0.0, 0.1875)
    """
    p, f = _check(p, feasible_eval)
    n, m = f.shape
    if n == 0:
        return Brier(float("nan"), float("nan"), float("nan"), float("nan"),
                     float("nan"), float("nan"), 0)
    obs = f.mean(axis=1)
    # f is 0/1, so mean_m (p - f)^2 = p^2 - 2 p obs + obs
    score = float(np.mean(p * p - 2 * p * obs + obs))
    rel = reliability(p, f, bins)
    full = rel.collects > 0
    w = rel.collects[full] / n
    base = float(obs.mean())
    r = float(np.sum(w * (rel.mean_p[full] - rel.observed[full]) ** 2))
    res = float(np.sum(w * (rel.observed[full] - base) ** 2))
    unc = base * (1 - base)
    return Brier(score, r, res, unc, score - (r - res + unc), base, n * m)


def brier_by_scenario(p: ArrayLike, feasible_eval: ArrayLike
                      ) -> NDArray[np.float64]:
    """``(M,)`` Brier score of ``p`` in each evaluation scenario (the mean
    over collects); their mean is :func:`brier_score`'s ``score``.

    Examples
    --------
    >>> brier_by_scenario([0.5, 1.0], [[1, 0], [1, 1]]).tolist()
    [0.125, 0.125]
    """
    p, f = _check(p, feasible_eval)
    if p.size == 0:
        return np.full(f.shape[1], np.nan)
    # f is 0/1: (p - f)^2 = p^2 - 2 p f + f
    return (float(p @ p) - 2.0 * (p @ f) + f.sum(axis=0)) / p.size


def brier_difference(p_a: ArrayLike, p_b: ArrayLike,
                     feasible_eval: ArrayLike) -> dict[str, float]:
    """Brier score of ``p_b`` minus that of ``p_a`` on the same evaluation
    scenarios, with a 95 % interval over the scenarios.

    The collects of one scenario share its orbit, so the scenarios are the
    independent draws: the interval is the mean per-scenario difference
    +- 1.96 of its standard error. An interval that holds 0 says the
    evaluation set cannot tell the two apart.

    Examples
    --------
    >>> d = brier_difference([1.0, 1.0], [0.5, 1.0], [[1, 0], [1, 1]])
    >>> d["difference"]  # 0.125 - 0.25
    -0.125
    """
    _, f = _check(p_a, feasible_eval)
    d = brier_by_scenario(p_b, f) - brier_by_scenario(p_a, f)
    m = d.size
    half = Z95 * float(d.std(ddof=1)) / np.sqrt(m) if m > 1 else np.nan
    mean = float(d.mean())
    return {"difference": mean, "low": float(mean - half),
            "high": float(mean + half)}


def compare_p(p_a: ArrayLike, p_b: ArrayLike) -> dict[str, float]:
    """Agreement of two estimates of p for the same collects.

    Returns
    -------
    dict
        ``mean_a``, ``mean_b``, ``mean_abs_diff``, ``max_abs_diff``,
        ``share_different`` (collects whose p differ by more than 1e-9),
        ``correlation`` (NaN when either is constant).

    Examples
    --------
    >>> compare_p([1.0, 0.5], [1.0, 0.7])["max_abs_diff"]
    0.2
    """
    a = np.asarray(p_a, dtype=np.float64)
    b = np.asarray(p_b, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 1:
        raise InvalidInstanceError(
            "p", f"the two estimates differ in shape: {a.shape}, {b.shape}")
    d = np.abs(a - b)
    corr = float("nan")
    if a.size > 1 and a.std() > 0 and b.std() > 0:
        corr = float(np.corrcoef(a, b)[0, 1])
    return {"mean_a": float(a.mean()), "mean_b": float(b.mean()),
            "mean_abs_diff": float(d.mean()),
            "max_abs_diff": round(float(d.max()), 12),
            "share_different": float((d > 1e-9).mean()),
            "correlation": corr}


@dataclass(frozen=True)
class Calibration:
    """Calibration of one instance's p on its evaluation set."""

    name: str
    num_collects: int
    num_planning: int
    num_evaluation: int
    reliability: Reliability
    brier: Brier


def calibration(instance: Instance, evaluation: EvaluationSet, *,
                bins: int | ArrayLike = 10,
                p: ArrayLike | None = None, name: str | None = None
                ) -> Calibration:
    """Reliability and Brier score of an instance's p on its evaluation set.

    Parameters
    ----------
    instance, evaluation
        The instance (its p) and its held-out scenarios (checked to match).
    bins
        See :func:`bin_edges`.
    p
        Another estimate of p for the same collects (e.g. from a
        linearised ensemble), scored instead of the instance's.
    name
        Label (default: the instance's name).
    """
    evaluation.check_matches(instance)
    pp = instance.p if p is None else np.asarray(p, dtype=np.float64)
    return Calibration(
        name=name or instance.name, num_collects=instance.num_collects,
        num_planning=instance.num_scenarios,
        num_evaluation=evaluation.num_scenarios,
        reliability=reliability(pp, evaluation.feasible, bins),
        brier=brier_score(pp, evaluation.feasible, bins))


def reliability_figure(tables: Mapping[str, Reliability], path: str | Path,
                       title: str = "Reliability of p(collect)") -> Path:
    """Reliability diagram: observed share against mean predicted p per
    bin, one series per table, with 95 % intervals over scenarios and the
    per-bin counts below.

    Parameters
    ----------
    tables
        ``{label: Reliability}``.
    path
        PNG to write (atomically).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, axc) = plt.subplots(
        2, 1, figsize=(6.4, 6.6), sharex=True,
        gridspec_kw={"height_ratios": [3, 1]})
    ax.plot([0, 1], [0, 1], ":", color="0.5", lw=1, label="calibrated")
    width = 0.8 / max(1, len(tables))
    for i, (label, r) in enumerate(tables.items()):
        full = r.collects > 0
        x, y = r.mean_p[full], r.observed[full]
        lo = np.minimum(r.scenario_low[full], r.wilson_low[full])
        hi = np.maximum(r.scenario_high[full], r.wilson_high[full])
        ax.errorbar(x, y, yerr=[y - lo, hi - y], fmt="o-", ms=4, lw=1,
                    capsize=3, color=f"C{i}", label=label)
        centres = (np.clip(r.edges[:-1], 0, 1) + np.clip(r.edges[1:], 0, 1))
        centres = centres[full] / 2
        step = float(np.min(np.diff(r.edges)))
        axc.bar(centres + (i - (len(tables) - 1) / 2) * width * step,
                r.collects[full], width=width * step, color=f"C{i}")
    ax.set_ylabel("observed share feasible (evaluation)")
    ax.set_xlim(-0.03, 1.03)
    ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(title, fontsize=10)
    axc.set_yscale("log")
    axc.set_ylabel("collects")
    axc.set_xlabel("predicted p (mean in bin)")
    axc.grid(alpha=0.3, axis="y")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path) as fh:
        fig.savefig(fh, format="png", dpi=130, bbox_inches="tight")
    plt.close(fig)
    return path
