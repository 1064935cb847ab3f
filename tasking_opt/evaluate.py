"""The one scorer: every plan from every solver is judged here.

* :func:`is_feasible` -- known collects, each at most once, at most one
  collect per target, and every consecutive pair an allowed transition
  (the transition relation is transitive, so consecutive pairs suffice);
* :func:`nominal_reward` -- reward of the distinct planned targets;
* :func:`expected_reward` -- sum of reward x p(collect);
* :func:`realised_rewards` -- per scenario of a feasibility matrix, the
  reward of distinct targets whose planned collect is feasible there;
* :func:`score` -- all of it, with mean, sd and quantiles over an
  evaluation set.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray

from .instance import EvaluationSet, Instance
from .plan import Plan

__all__ = [
    "Feasibility",
    "Score",
    "expected_reward",
    "is_feasible",
    "nominal_reward",
    "realised_rewards",
    "score",
]

QUANTILES = (0.05, 0.5, 0.95)


@dataclass(frozen=True)
class Feasibility:
    """Verdict of :func:`is_feasible`; truthy iff feasible."""

    ok: bool
    reason: str | None = None

    def __bool__(self) -> bool:
        return self.ok


def is_feasible(plan: Plan, instance: Instance) -> Feasibility:
    """Whether ``plan`` can be flown on ``instance``'s nominal trajectory.

    Parameters
    ----------
    plan
        Collects in the order they are taken.
    instance
        The instance the plan is for.

    Returns
    -------
    Feasibility
        ``ok`` and, when not, the first reason found.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> inst = chain_instance(3)
    >>> bool(is_feasible(Plan([0, 2]), inst))
    True
    >>> print(is_feasible(Plan([2, 0]), inst).reason)  # doctest: +ELLIPSIS
    collect 0 may not follow collect 2 (starts -23.0 s after it ends, ...)
    """
    idx = plan.collects
    n = instance.num_collects
    if plan.instance_fingerprint not in (None, instance.fingerprint):
        return Feasibility(False, "plan was made for another instance")
    bad = (idx < 0) | (idx >= n)
    if bad.any():
        return Feasibility(False, f"unknown collect {int(idx[bad][0])}")
    uniq, counts = np.unique(idx, return_counts=True)
    if (counts > 1).any():
        return Feasibility(
            False, f"collect {int(uniq[counts > 1][0])} taken twice"
        )
    tgt = instance.collects.target[idx]
    tu, tc = np.unique(tgt, return_counts=True)
    if (tc > 1).any():
        t = int(tu[tc > 1][0])
        return Feasibility(
            False, f"target {instance.targets.id[t]!r} (#{t}) taken twice"
        )
    if idx.size > 1:
        ok = instance.may_follow(idx[:-1], idx[1:])
        if not ok.all():
            i = int(np.flatnonzero(~ok)[0])
            a, b = int(idx[i]), int(idx[i + 1])
            return Feasibility(False, _transition_reason(instance, a, b))
    return Feasibility(True)


def _transition_reason(instance: Instance, a: int, b: int) -> str:
    c = instance.collects
    gap = float(c.start[b] - c.end[a])
    need = float(instance.slew.slew_time(c.los_end[a], c.los_start[b]))
    return (
        f"collect {b} may not follow collect {a} (starts {gap:.1f} s "
        f"after it ends, slew and settle need {need:.1f} s)"
    )


def _distinct(plan: Plan, instance: Instance) -> NDArray[np.int64]:
    """Plan collects that count: the first collect of each target."""
    idx = plan.collects[(plan.collects >= 0) &
                        (plan.collects < instance.num_collects)]
    _, first = np.unique(instance.collects.target[idx], return_index=True)
    return idx[np.sort(first)]


def nominal_reward(plan: Plan, instance: Instance) -> float:
    """Sum of rewards of the distinct targets the plan images."""
    idx = _distinct(plan, instance)
    return float(instance.collect_reward[idx].sum())


def expected_reward(plan: Plan, instance: Instance) -> float:
    """Sum over planned collects of reward x p(collect)."""
    idx = _distinct(plan, instance)
    return float((instance.collect_reward[idx] * instance.p[idx]).sum())


def realised_rewards(
    plan: Plan, instance: Instance, feasible: NDArray[np.bool_] | None = None
) -> NDArray[np.float64]:
    """Realised reward in each scenario.

    Parameters
    ----------
    plan
        The plan.
    instance
        Its instance.
    feasible
        ``(num_collects, S)`` feasibility matrix; the planning scenarios of
        the instance by default, or an evaluation set's.

    Returns
    -------
    numpy.ndarray
        ``(S,)`` reward of distinct targets whose planned collect is
        feasible in each scenario.
    """
    feas = instance.feasible if feasible is None else feasible
    idx = _distinct(plan, instance)
    return instance.collect_reward[idx] @ feas[idx].astype(np.float64)


@dataclass(frozen=True)
class Score:
    """Everything the scorer says about one plan."""

    feasible: bool
    reason: str | None
    num_collects: int
    nominal: float
    expected: float
    planning_mean: float
    realised_mean: float | None = None
    realised_sd: float | None = None
    realised_q05: float | None = None
    realised_q50: float | None = None
    realised_q95: float | None = None
    num_evaluation: int = 0

    def as_dict(self) -> dict[str, object]:
        return asdict(self)


def score(
    plan: Plan, instance: Instance, evaluation: EvaluationSet | None = None
) -> Score:
    """Score a plan: feasibility, nominal, expected and realised reward.

    Parameters
    ----------
    plan, instance
        What to score.
    evaluation
        Held-out scenarios; realised statistics are filled in when given.
        The sd is the sample standard deviation (``ddof=1``).
    """
    verdict = is_feasible(plan, instance)
    planning = realised_rewards(plan, instance)
    kw: dict[str, object] = {}
    if evaluation is not None:
        evaluation.check_matches(instance)
        r = realised_rewards(plan, instance, evaluation.feasible)
        q = np.quantile(r, QUANTILES)
        kw = {
            "realised_mean": float(r.mean()),
            "realised_sd": float(r.std(ddof=1)) if r.size > 1 else 0.0,
            "realised_q05": float(q[0]),
            "realised_q50": float(q[1]),
            "realised_q95": float(q[2]),
            "num_evaluation": int(r.size),
        }
    return Score(
        feasible=verdict.ok,
        reason=verdict.reason,
        num_collects=len(plan),
        nominal=nominal_reward(plan, instance),
        expected=expected_reward(plan, instance),
        planning_mean=float(planning.mean()),
        **kw,  # type: ignore[arg-type]
    )
