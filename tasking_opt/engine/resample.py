"""New planning scenarios for an existing instance.

An instance's collects come from its nominal trajectory; its planning
scenarios only say where each collect is feasible. :func:`with_planning`
keeps the collects (so plans and evaluation sets carry over index for
index) and replaces the K planning scenarios by those of another ensemble,
typically hundreds of cheap linearised trajectories of the same case. The
evaluation set stays what it was: the new draws come from the planning
stream, independent of the held-out one.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import InvalidInstanceError
from ..instance import EvaluationSet, Instance, Metadata
from .access import find_windows
from .collects import feasibility
from .generate import EDGE_TOLERANCE, trajectories
from .scenario import Scenario

__all__ = ["planning_ensemble", "with_planning"]


def planning_ensemble(
    instance: Instance, scenario: Scenario, *, linear: bool = True,
    progress: bool = True,
) -> np.ndarray:
    """Feasibility of ``instance``'s collects in the planning trajectories
    of ``scenario`` (its K, seed and case).

    Parameters
    ----------
    instance
        The instance whose collects are kept.
    scenario
        The scenario of the new ensemble; its ``planning_scenarios`` is K.
        One evaluation trajectory is made too (the engine needs one) and
        dropped.
    linear
        Linearised (STM) planning trajectories (cheap; the default) or
        full propagation.
    progress
        Progress bars.

    Returns
    -------
    numpy.ndarray
        ``(num_collects, K)`` bool.
    """
    k = scenario.planning_scenarios
    sc = scenario.replace(evaluation_scenarios=1)
    traj = trajectories(sc, linear=linear, progress=progress)
    t = instance.targets
    sets = find_windows(
        traj, t.lat, t.lon, t.alt,
        max_off_nadir=sc.sensor.max_off_nadir,
        min_elevation=sc.sensor.min_elevation, tol=EDGE_TOLERANCE,
        trajectories=range(1, 1 + k), progress=progress)
    return feasibility(instance.collects, sets)


def with_planning(
    instance: Instance, evaluation: EvaluationSet, feasible: np.ndarray,
    note: str, linear: bool = True,
) -> tuple[Instance, EvaluationSet]:
    """``instance`` with the planning scenarios ``feasible``, and
    ``evaluation`` re-bound to it.

    Parameters
    ----------
    instance, evaluation
        An instance and its evaluation set.
    feasible
        ``(num_collects, K)`` new planning feasibility.
    note
        What the new scenarios are (recorded in the metadata and appended
        to the name).
    linear
        Whether they come from the linearised ensemble (the metadata's
        ``ensemble`` then names the planning one apart).

    Raises
    ------
    InvalidInstanceError
        ``feasible`` has the wrong number of rows.
    """
    evaluation.check_matches(instance)
    if feasible.shape[0] != instance.num_collects:
        raise InvalidInstanceError(
            "scenarios.feasible",
            f"has {feasible.shape[0]} rows, instance has "
            f"{instance.num_collects} collects")
    m = instance.meta
    scen = dict(m.scenario)
    scen["planning_scenarios"] = int(feasible.shape[1])
    scen["planning_ensemble"] = note
    ev_kind = str(scen.get("ensemble", "nonlinear")).split(", ")[-1]
    ev_kind = ev_kind.removesuffix(" evaluation")
    plan_kind = "linear" if linear else "nonlinear"
    scen["ensemble"] = plan_kind if plan_kind == ev_kind else \
        f"{plan_kind} planning, {ev_kind} evaluation"
    meta = Metadata(f"{m.name}-{note}", m.epoch, m.horizon, m.seed,
                    m.generator, scen)
    new = instance.replace(feasible=feasible, meta=meta)
    ev = EvaluationSet(new.fingerprint, evaluation.feasible, evaluation.meta)
    return new, ev
