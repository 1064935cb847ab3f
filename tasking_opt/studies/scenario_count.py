"""How the realised reward grows with the number K of planning scenarios.

p from K = 10 scenarios comes in steps of 0.1, and a planner that
maximises a sample average over 10 scenarios fits those 10. The study
makes one instance with the largest K (by default its planning scenarios
from the linearised ensemble, which makes hundreds cheap, and its
evaluation scenarios fully propagated), cuts it to the first K planning
scenarios for each K -- the planning streams are nested, so the first K of
300 are exactly the K a K-scenario run draws -- runs every planner on each
cut and scores every plan on the one held-out evaluation set.

* :func:`scenario_subset` -- an instance cut to its first K scenarios;
* :func:`cvar` -- the scorer's CVaR (:func:`tasking_opt.evaluate.cvar`);
* :func:`scenario_count_rows` -- the grid (K x planner) on an instance;
* :func:`scenario_count_study` -- generate, then the grid;
* :func:`scenario_count_figure` -- realised mean and CVaR against K.
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ..evaluate import cvar, score
from ..exceptions import InvalidInstanceError
from ..instance import EvaluationSet, Instance
from ..io import atomic_write

__all__ = [
    "COLUMNS",
    "Planner",
    "cvar",
    "scenario_count_figure",
    "scenario_count_rows",
    "scenario_count_study",
    "scenario_subset",
]

log = logging.getLogger("tasking_opt")

#: Columns of a study row, in table order.
COLUMNS = [
    "k", "label", "solver", "settings", "status", "runtime", "objective",
    "bound", "gap", "collects", "feasible", "nominal", "expected",
    "planning_mean", "planning_cvar", "realised_mean", "realised_sd", "realised_cvar",
    "realised_q05", "num_evaluation",
]


@dataclass(frozen=True)
class Planner:
    """A labelled solver setting of the study.

    Parameters
    ----------
    label
        Name in tables and figures.
    solver
        Registered solver name.
    options
        Solver options (common ones such as ``time_limit`` are added by
        the study).
    """

    label: str
    solver: str
    options: dict[str, Any] = field(default_factory=dict)

    @property
    def settings(self) -> str:
        return json.dumps(self.options, sort_keys=True, default=str)


def scenario_subset(instance: Instance, k: int) -> Instance:
    """``instance`` with only its first ``k`` planning scenarios.

    The metadata's ``planning_scenarios`` says ``k`` and keeps the
    original count as ``planning_scenarios_of``.
    """
    if not 1 <= k <= instance.num_scenarios:
        raise InvalidInstanceError(
            "scenarios.feasible",
            f"{k} planning scenarios asked, the instance has "
            f"{instance.num_scenarios}")
    if k == instance.num_scenarios:
        return instance
    sc = dict(instance.meta.scenario)
    sc["planning_scenarios_of"] = instance.num_scenarios
    sc["planning_scenarios"] = k
    return instance.replace(feasible=instance.feasible[:, :k],
                            meta=replace(instance.meta, scenario=sc))


def _num(x: Any) -> Any:
    return "" if x is None else x


def scenario_count_rows(
    instance: Instance,
    evaluation: EvaluationSet,
    ks: Sequence[int],
    planners: Sequence[Planner],
    *,
    time_limit: float | None = None,
    seed: int = 0,
    threads: int | None = 1,
    alpha: float = 0.1,
    done: Iterable[Mapping[str, Any]] = (),
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run every planner on the instance cut to each K; score on the
    evaluation set.

    Parameters
    ----------
    instance
        The instance with at least ``max(ks)`` planning scenarios.
    evaluation
        Its held-out scenarios (the same for every K).
    ks
        Planning scenario counts.
    planners
        The settings to run.
    time_limit, seed, threads
        Common solver options of every run.
    alpha
        CVaR level of the realised reward (the worst ``alpha`` share).
    done
        Rows already finished (same ``k``, ``label`` and ``settings``):
        kept and not rerun.
    on_row
        Called with each new row as it finishes.

    Returns
    -------
    list of dict
        One row per (K, planner), in grid order, keys :data:`COLUMNS`:
        ``planning_mean`` and ``planning_cvar`` are over the plan's own K
        planning scenarios (in sample), the ``realised_*`` columns over
        the evaluation scenarios (CVaR of the worst ``alpha`` share).
    """
    evaluation.check_matches(instance)
    ks = _checked_counts(ks, instance.num_scenarios)
    finished = {(int(r["k"]), str(r["label"]), str(r["settings"])): dict(r)
                for r in done}
    common: dict[str, Any] = {"seed": seed}
    if time_limit is not None:
        common["time_limit"] = time_limit
    if threads is not None:
        common["threads"] = threads
    rows = []
    for k in ks:
        sub = scenario_subset(instance, k)
        for pl in planners:
            key = (k, pl.label, pl.settings)
            if key in finished:
                rows.append(finished[key])
                continue
            row = _run_row(sub, evaluation, k, pl, common, alpha)
            rows.append(row)
            if on_row is not None:
                on_row(row)
    return rows


def _checked_counts(ks: Sequence[int], available: int) -> list[int]:
    """The distinct planning scenario counts, sorted; refused unless each
    lies in ``[1, available]``."""
    out = sorted({int(k) for k in ks})
    if not out:
        raise InvalidInstanceError("k", "no planning scenario count given")
    if out[0] < 1 or out[-1] > available:
        raise InvalidInstanceError(
            "scenarios.feasible",
            f"K must lie in [1, {available}] (the instance's "
            f"planning scenarios), got {out[0]}..{out[-1]}")
    return out


def _run_row(sub: Instance, evaluation: EvaluationSet, k: int,
             pl: Planner, common: Mapping[str, Any],
             alpha: float) -> dict[str, Any]:
    """One planner on the instance cut to ``k`` scenarios: its row."""
    from ..solvers import solve

    t0 = time.perf_counter()
    res = solve(sub, solver=pl.solver, **{**common, **pl.options})
    wall = time.perf_counter() - t0
    s = score(res.plan, sub, evaluation, alpha=alpha)
    return {
        "k": k, "label": pl.label, "solver": pl.solver,
        "settings": pl.settings, "status": res.status.value,
        "runtime": round(wall, 3), "objective": res.objective,
        "bound": _num(res.bound), "gap": _num(res.gap),
        "collects": len(res.plan), "feasible": s.feasible,
        "nominal": s.nominal, "expected": s.expected,
        "planning_mean": s.planning_mean,
        "planning_cvar": s.planning_cvar,
        "realised_mean": s.realised_mean,
        "realised_sd": s.realised_sd,
        "realised_cvar": s.realised_cvar,
        "realised_q05": s.realised_q05,
        "num_evaluation": s.num_evaluation,
    }


def scenario_count_study(
    scenario: str | Path,
    case: str | None,
    targets: int,
    ks: Sequence[int],
    planners: Sequence[Planner],
    seed: int = 0,
    *,
    linear: bool = True,
    evaluation_linear: bool = False,
    workers: int | None = None,
    progress: bool = True,
    cache: str | Path | None = None,
    overrides: Mapping[str, Any] | None = None,
    say: Callable[[str], None] = lambda _: None,
    **kw: Any,
) -> list[dict[str, Any]]:
    """Generate one instance with ``max(ks)`` planning scenarios, then
    :func:`scenario_count_rows`.

    Parameters
    ----------
    scenario
        Scenario TOML.
    case
        Its named case (e.g. ``"sigma-1000m"``), or None.
    targets
        Number of targets drawn from the scenario's target source.
    ks, planners
        As for :func:`scenario_count_rows`.
    seed
        Scenario seed (the solvers get it too).
    linear, evaluation_linear
        Ensembles of the planning and evaluation trajectories (default:
        linearised planning, fully propagated evaluation).
    workers, progress
        Propagation processes and progress bars.
    cache
        Stem for the instance and its evaluation set (``STEM.npz``,
        ``STEM.eval.npz``): reused when they are there with the same
        seed and enough planning scenarios, written otherwise.
    overrides
        Scenario settings replaced (e.g. a shorter ``horizon``).
    say
        Progress lines.
    **kw
        Passed to :func:`scenario_count_rows`.
    """
    from ..engine.generate import generate
    from ..engine.scenario import load_scenario
    from ..io import read_evaluation, read_instance, write_together

    kmax = max(int(k) for k in ks)
    over = {**(overrides or {}), "seed": seed, "planning_scenarios": kmax}
    src = load_scenario(scenario, case=case, **over).targets
    tab: dict[str, Any] = {"source": src.source, "count": int(targets)}
    if src.path is not None:
        tab["path"] = str(Path(src.path).resolve())
    sc = load_scenario(scenario, case=case, **{**over, "targets": tab})
    inst = ev = None
    if cache is not None:
        ip = Path(f"{cache}.npz")
        ep = Path(f"{cache}.eval.npz")
        try:
            inst, ev = read_instance(ip), read_evaluation(ep)
            ev.check_matches(inst)
            if inst.meta.seed != seed or inst.num_scenarios < kmax:
                inst = ev = None
            else:
                say(f"reusing {ip}")
        except (InvalidInstanceError, OSError):
            inst = ev = None
    if inst is None or ev is None:
        say(f"generating: {targets} targets, 1 nominal + {kmax} planning "
            f"({'linearised' if linear else 'nonlinear'}) + "
            f"{sc.evaluation_scenarios} evaluation "
            f"({'linearised' if evaluation_linear else 'nonlinear'}) "
            "trajectories")
        t0 = time.perf_counter()
        inst, ev = generate(sc, linear=linear,
                            evaluation_linear=evaluation_linear,
                            workers=workers, progress=progress)
        say(f"generated in {time.perf_counter() - t0:.1f} s: "
            f"{inst.num_collects} collects")
        if cache is not None:
            Path(cache).parent.mkdir(parents=True, exist_ok=True)
            write_together([(inst, Path(f"{cache}.npz")),
                            (ev, Path(f"{cache}.eval.npz"))])
    return scenario_count_rows(inst, ev, ks, planners, seed=seed, **kw)


def scenario_count_figure(rows: Sequence[Mapping[str, Any]],
                          path: str | Path, *, alpha: float = 0.1,
                          title: str = "Realised reward against planning "
                          "scenarios K") -> Path:
    """Realised mean (with the in-sample planning mean dashed) and
    realised CVaR against K, one line per planner.

    Parameters
    ----------
    rows
        Rows of :func:`scenario_count_rows`.
    path
        PNG to write (atomically).
    alpha
        The CVaR level of the rows (for the label).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = list(dict.fromkeys(str(r["label"]) for r in rows))
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.2))
    ks = sorted({int(r["k"]) for r in rows})
    for i, lab in enumerate(labels):
        mine = sorted((r for r in rows if r["label"] == lab),
                      key=lambda r: int(r["k"]))
        k = [int(r["k"]) for r in mine]
        # shrinking markers of their own: planners that return the same
        # plan draw on top of each other
        style = {"color": f"C{i}", "marker": "osD^v"[i % 5],
                 "ms": max(3.0, 8.0 - 1.5 * i)}
        a1.plot(k, [float(r["realised_mean"]) for r in mine], "-",
                label=f"{lab}: realised", **style)
        a1.plot(k, [float(r["planning_mean"]) for r in mine], "--",
                color=f"C{i}", alpha=0.6, label=f"{lab}: in sample")
        a2.plot(k, [float(r["realised_cvar"]) for r in mine], "-",
                label=lab, **style)
    for ax, ylab in ((a1, "mean reward"),
                     (a2, f"realised CVaR, worst {100 * alpha:g} %")):
        ax.set_xscale("log")
        ax.set_xticks(ks, [str(k) for k in ks])
        ax.minorticks_off()
        ax.set_xlabel("planning scenarios K")
        ax.set_ylabel(ylab)
        ax.grid(alpha=0.3)
    a1.legend(fontsize=7)
    a2.legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path) as fh:
        fig.savefig(fh, format="png", dpi=130, bbox_inches="tight")
    plt.close(fig)
    return path
