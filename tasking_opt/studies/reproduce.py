"""Reproduce the paper's study: Tables 3-4, the nominal line, Figures 1-2.

The study (Table 5 of the paper): 600 and 1200 WRS-2 targets x position
sigma 1000, 2500 and 5000 m; 10 planning and 100 evaluation trajectories of
the Table 1 force model over 24 h; the paper's three planners as it ran them
(pairwise MILP, graph longest path, MDP forward search) and our better ones
(strong MILP on the expected and on the scenario objective, Lagrangian
graph, MCTS); and the robust planners the paper left open (scenario MILP
with backup collects, CVaR MILP, MDP with scenario memory, and the
mean-risk MILP traced over its weight), which plan on K = 100 linearised
planning scenarios of the same case (the same collects; draws independent
of the evaluation set). Every plan is scored by the shared scorer on the
held-out trajectories.

To save work, each uncertainty case is propagated once and both target sets
are cut from it; the 600 targets are a seeded subset of the 1200. Every
stage is resumable: instances already written are reused, finished solver
runs are skipped.
"""

from __future__ import annotations

import json
import logging
import platform
import re
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from importlib import metadata, resources
from pathlib import Path
from typing import Any

import numpy as np

from .._version import __version__
from ..evaluate import cvar, realised_rewards
from ..exceptions import InvalidInstanceError
from ..instance import Targets
from ..io import atomic_write, read_evaluation, read_instance, read_plan, write
from .experiments import RunSpec, markdown_table, run_grid
from .paper import NOMINAL_600, TABLE34

__all__ = ["SolverSetting", "Study", "paper_scenario_path", "run_study",
           "solve_cases"]

log = logging.getLogger("tasking_opt")


def paper_scenario_path() -> Path:
    """The paper's scenario file shipped inside the package."""
    return Path(str(resources.files("tasking_opt") / "data" / "paper.toml"))


@dataclass(frozen=True)
class SolverSetting:
    """A named solver setting of the study."""

    label: str
    solver: str
    options: dict[str, Any]
    paper: str | None = None  # which of the paper's planners it re-runs
    #: plan on this many linearised planning scenarios (None: the case's
    #: own K = 10 Monte Carlo ones)
    planning_scenarios: int | None = None
    #: a row of Tables 3-4 (False: the frontier figure only)
    table: bool = True


#: Planning scenarios of the robust rows: p in steps of 0.01 and a sample
#: average that no longer over-fits (docs/scenarios-and-calibration.md).
ROBUST_K = 100
#: Risk weights of the mean-risk MILP on the frontier figure (0 is the
#: scenario row, infinity the CVaR row).
FRONTIER_WEIGHTS = (1.0,)


#: The paper's planners as it ran them, then ours.
SOLVERS: tuple[SolverSetting, ...] = (
    # the paper's graph and MILP plan on the nominal reward (SatelliteTasking
    # .jl: edge weights and objective are the reward); only its MDP uses p
    SolverSetting("graph (paper)", "graph",
                  {"method": "paper", "weights": "nominal"}, "graph"),
    SolverSetting("milp pairwise (paper)", "milp",
                  {"formulation": "pairwise", "objective": "nominal"},
                  "milp"),
    SolverSetting("mdp forward search d=3 (paper)", "mdp", {"depth": 3},
                  "mdp"),
    SolverSetting("milp strong, expected", "milp",
                  {"formulation": "strong", "objective": "expected"}),
    SolverSetting("milp strong, scenario (SAA)", "milp",
                  {"formulation": "strong", "objective": "scenario"}),
    SolverSetting("graph lagrangian", "graph",
                  {"method": "lagrangian", "weights": "expected"}),
    SolverSetting("mcts", "mcts", {}),
    SolverSetting("greedy", "greedy", {"rule": "probability"}),
    # the robust planners, on K = 100 planning scenarios
    SolverSetting("milp strong, expected, K=100", "milp",
                  {"formulation": "strong", "objective": "expected"},
                  planning_scenarios=ROBUST_K),
    SolverSetting("milp scenario + backups, K=100", "milp",
                  {"formulation": "strong", "objective": "scenario",
                   "max_collects_per_target": 2},
                  planning_scenarios=ROBUST_K),
    SolverSetting("milp CVaR10 + backups, K=100", "milp",
                  {"formulation": "strong", "objective": "cvar",
                   "cvar_alpha": 0.1, "max_collects_per_target": 2},
                  planning_scenarios=ROBUST_K),
    SolverSetting("mdp d=3 scenario memory, K=100", "mdp",
                  {"depth": 3, "max_collects_per_target": 2},
                  planning_scenarios=ROBUST_K),
    *(SolverSetting(f"milp mean-risk lambda={w:g} + backups, K=100", "milp",
                    {"formulation": "strong", "objective": "mean-risk",
                     "cvar_alpha": 0.1, "risk_weight": w,
                     "max_collects_per_target": 2},
                    planning_scenarios=ROBUST_K, table=False)
      for w in FRONTIER_WEIGHTS),
)


@dataclass(frozen=True)
class Study:
    """Sizes and settings of one reproduction run.

    Parameters
    ----------
    targets
        Target counts (the paper: 600 and 1200).
    cases
        Uncertainty cases of the paper scenario (its ``[cases.*]`` names).
    overrides
        Scenario settings replaced for this run (a quick run shrinks them).
    time_limit
        Per solver run, s.
    figure_cases
        Cases for Figures 1-2 (start-time spread); the ones not propagated
        for the tables use the linearised ensemble.
    """

    targets: tuple[int, ...] = (600, 1200)
    cases: tuple[str, ...] = ("sigma-1000m", "sigma-2500m", "sigma-5000m")
    overrides: dict[str, Any] = field(default_factory=dict)
    time_limit: float = 300.0
    figure_cases: tuple[str, ...] = (
        "sigma-1m", "sigma-10m", "sigma-100m", "sigma-1000m", "sigma-2500m",
        "sigma-5000m",
    )
    solvers: tuple[SolverSetting, ...] = SOLVERS

    @classmethod
    def quick(cls) -> Study:
        """A small version that runs in a few minutes on 2 cores."""
        return cls(
            targets=(100, 200),
            overrides={
                "horizon": 6 * 3600.0,
                "evaluation_scenarios": 40,
                "force_model": {
                    "gravity_degree": 20, "gravity_order": 20, "drag": True,
                    "srp": True, "sun": True, "moon": True,
                    "relativity": True, "integrator": "rk4", "step": 10.0,
                    "stm_gravity_degree": 8,
                },
            },
            time_limit=30.0,
            figure_cases=("sigma-100m", "sigma-1000m", "sigma-5000m"),
        )


def _sigma(case: str) -> int:
    return int(case.removeprefix("sigma-").removesuffix("m"))


def _versions() -> dict[str, str]:
    out = {"tasking_opt": __version__, "python": platform.python_version()}
    for pkg in ("brahe", "numpy", "scipy", "networkx", "pyomo", "highspy",
                "cvxpy", "numba"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "-"
    return out


def _nested_targets(all_targets: Targets, counts: Sequence[int],
                    seed: int) -> dict[int, Targets]:
    """Target sets for each count, each a seeded subset of the next larger."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 600_1200]))
    out: dict[int, Targets] = {}
    idx = np.arange(len(all_targets))
    for n in sorted(counts, reverse=True):
        if n > idx.size:
            raise InvalidInstanceError(
                "targets", f"{n} targets asked, {idx.size} available")
        idx = np.sort(rng.choice(idx, size=n, replace=False))
        out[n] = all_targets.take(idx)
    return out


def _make_instances(
    study: Study, out: Path, seed: int, workers: int | None,
    progress: bool, say: Callable[[str], None],
) -> tuple[list[tuple[str, str, Path]], dict[str, float]]:
    """Generate (or reuse) every (targets, case) instance; returns
    ``[(case, label, path)]`` and stage timings."""
    from ..engine.generate import (
        instance_from_trajectories,
        load_targets,
        trajectories,
    )
    from ..engine.orbit.initial import scenario_streams
    from ..engine.scenario import load_scenario

    inst_dir = out / "instances"
    inst_dir.mkdir(parents=True, exist_ok=True)
    made: list[tuple[str, str, Path]] = []
    timings: dict[str, float] = {}
    base = load_scenario(paper_scenario_path(), seed=seed, **study.overrides)
    _, _, target_ss = scenario_streams(seed)
    wrs = load_targets(base.replace(targets=replace(base.targets,
                                                    count=None)), target_ss,
                       progress=progress)
    sets = _nested_targets(wrs, study.targets, seed)
    for case in study.cases:
        sc = load_scenario(paper_scenario_path(), case=case, seed=seed,
                           **study.overrides)
        todo = []
        for n in study.targets:
            path = inst_dir / f"paper-{n}t-{case}.npz"
            try:
                inst = read_instance(path)
                read_evaluation(path.with_name(path.stem + ".eval.npz"))
                reuse = inst.meta.seed == seed
            except InvalidInstanceError:
                reuse = False
            if reuse:
                say(f"reusing {path}")
            else:
                todo.append((n, path))
            made.append((case, f"{n} targets", path))
        if not todo:
            continue
        say(f"propagating {case}: 1 nominal + "
            f"{sc.planning_scenarios} + {sc.evaluation_scenarios} "
            "trajectories")
        t0 = time.perf_counter()
        traj = trajectories(sc, workers=workers, progress=progress)
        timings[f"propagate {case}"] = time.perf_counter() - t0
        for n, path in todo:
            t0 = time.perf_counter()
            inst, ev = instance_from_trajectories(sc, traj, sets[n],
                                                  progress=progress)
            write(inst, path)
            write(ev, path.with_name(path.stem + ".eval.npz"))
            timings[f"instance {n} {case}"] = time.perf_counter() - t0
            say(f"wrote {path}: {inst.num_collects} collects, "
                f"{np.unique(inst.windows.target).size} of {n} targets "
                "with a window")
    return made, timings


def _eval_path(path: Path) -> Path:
    return path.with_name(path.stem + ".eval.npz")


def _planning_instances(
    study: Study, made: list[tuple[str, str, Path]], seed: int,
    progress: bool, say: Callable[[str], None],
) -> tuple[dict[tuple[Path, int], Path], dict[str, float]]:
    """For every K the robust rows ask, each instance again with K
    linearised planning scenarios (same collects, same evaluation set);
    ``{(instance path, K): path}`` and stage timings."""
    from ..engine.resample import planning_ensemble, with_planning
    from ..engine.scenario import load_scenario

    ks = sorted({s.planning_scenarios for s in study.solvers
                 if s.planning_scenarios})
    out: dict[tuple[Path, int], Path] = {}
    timings: dict[str, float] = {}
    for k in ks:
        for case, _, path in made:
            pk = path.with_name(f"{path.stem}-k{k}.npz")
            out[(path, k)] = pk
            try:
                read_instance(pk)
                read_evaluation(_eval_path(pk))
                say(f"reusing {pk}")
                continue
            except InvalidInstanceError:
                pass
            t0 = time.perf_counter()
            sc = load_scenario(paper_scenario_path(), case=case, seed=seed,
                               **{**study.overrides,
                                  "planning_scenarios": k})
            inst = read_instance(path)
            feas = planning_ensemble(inst, sc, progress=progress)
            new, ev = with_planning(inst, read_evaluation(_eval_path(path)),
                                    feas, f"k{k}")
            write(new, pk)
            write(ev, _eval_path(pk))
            timings[f"planning K={k} {path.stem}"] = time.perf_counter() - t0
            say(f"wrote {pk}: {k} linearised planning scenarios")
    return out, timings


def _by_label(rows: list[dict[str, str]]) -> dict[tuple[str, str], dict]:
    """Rows by (instance, label); a row planned on more scenarios
    (``...-k100``) counts for its base instance."""
    return {(re.sub(r"-k\d+$", "", r["instance"]), r["label"]): r
            for r in rows}


def _table(rows: list[dict[str, str]], n: int, cases: Sequence[str],
           solvers: Sequence[SolverSetting]) -> str:
    """Markdown: one row per planner, runtime/mean/sd per case, paper
    beside ours where it has a number."""
    by = _by_label(rows)
    solvers = [s for s in solvers if s.table]
    head = ["planner"]
    for c in cases:
        head += [f"{_sigma(c)} m: runtime s", "mean", "sd"]
    head += ["paper (1000 m): runtime s / mean / sd"]
    lines = ["| " + " | ".join(head) + " |",
             "|" + "|".join("---" for _ in head) + "|"]
    for s in solvers:
        cells = [s.label]
        for c in cases:
            r = by.get((f"paper-{n}t-{c}", s.label))
            if r is None:
                cells += ["-", "-", "-"]
            else:
                cells += [f"{float(r['runtime']):.1f}",
                          f"{float(r['realised_mean']):.1f}",
                          f"{float(r['realised_sd']):.1f}"]
        ref = TABLE34.get((n, 1000), {}).get(s.paper or "", None)
        if s.paper and ref is None and (n, 1000) in TABLE34:
            cells.append("did not finish in 12 h")
        elif ref is None:
            cells.append("")
        else:
            cells.append(f"{ref[0]:,.0f} / {ref[1]:.0f} / {ref[2]:.0f}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _nominal_line(rows: list[dict[str, str]], n: int, case: str,
                  solvers: Sequence[SolverSetting]) -> str:
    by = _by_label(rows)
    solvers = [s for s in solvers if s.table]
    lines = ["| planner | nominal reward (ours) | paper (600 targets) |",
             "|---|---|---|"]
    for s in solvers:
        r = by.get((f"paper-{n}t-{case}", s.label))
        ours = "-" if r is None else f"{float(r['nominal']):.0f}"
        ref = NOMINAL_600.get(s.paper or "") if n == 600 else None
        lines.append(f"| {s.label} | {ours} | "
                     f"{'' if ref is None else f'{ref:.0f}'} |")
    return "\n".join(lines)


def _figures(out: Path, study: Study, rows: list[dict[str, str]],
             made: list[tuple[str, str, Path]], seed: int,
             progress: bool) -> list[Path]:
    from .. import plots

    figs: list[Path] = []
    # realised reward distributions, one panel per instance
    data: dict[str, dict[str, np.ndarray]] = {}
    frontier: dict[str, dict[str, tuple[float, float]]] = {}
    for case, label, path in made:
        inst = read_instance(path)
        ev = read_evaluation(path.with_name(path.stem + ".eval.npz"))
        panel = data.setdefault(f"{label}, {_sigma(case)} m", {})
        by = _by_label([r for r in rows if r["plan"]])
        front = frontier.setdefault(f"{label}, {_sigma(case)} m", {})
        for s in study.solvers:  # the same box order in every panel
            r = by.get((path.stem, s.label))
            if r is None:
                continue
            got = realised_rewards(read_plan(r["plan"]), inst, ev.feasible)
            front[s.label] = (float(got.mean()), cvar(got, 0.1))
            if s.table:
                panel[s.label] = got
    figs.append(plots.realised_distributions(
        data, out / "figures" / "realised_reward.png"))
    figs.append(plots.risk_frontier(
        frontier, out / "figures" / "mean_vs_cvar.png",
        traced=[s.label for s in study.solvers
                if s.options.get("objective") in ("scenario", "mean-risk",
                                                  "cvar")
                and s.options.get("max_collects_per_target", 1) > 1]))
    # a plan timeline and a target map for the paper's main case
    main = next((p for c, _, p in made if c == "sigma-1000m"), made[0][2])
    inst = read_instance(main)
    best = [r for r in rows if r["instance"] == main.stem and r["plan"]]
    if best:
        r = max(best, key=lambda r: float(r["realised_mean"] or 0))
        plan = read_plan(r["plan"])
        figs.append(plots.plan_timeline(
            inst, plan, out / "figures" / "plan_timeline.png"))
        figs.append(plots.target_map(
            inst, plan, out / "figures" / "target_map.png",
            title=f"{main.stem}: targets imaged by {r['label']}"))
    # Figures 1 and 2: window start-time spread, six cases, linearised
    # ensembles (they agree with full propagation to 3 digits here; see
    # docs/targets-and-access.md)
    from .spread import spread_study, write_study

    n = min(study.targets)
    results = spread_study(
        paper_scenario_path(), cases=study.figure_cases, targets=n,
        seed=seed, overrides=study.overrides, progress=progress,
    )
    horizon = float(study.overrides.get("horizon", 86400.0))
    figs += [p for p in write_study(results, out / "figures", horizon)
             if p.suffix == ".png"]
    return figs


def solve_cases(
    made: Sequence[tuple[str, str, Path]],
    planning: dict[tuple[Path, int], Path],
    solvers: Sequence[SolverSetting], time_limit: float, seed: int,
    out: Path, workers: int | None, say: Callable[[str], None],
) -> tuple[list[dict[str, str]], float]:
    """Run every solver setting on every ``(case, label, instance)`` of
    ``made`` into ``out/results.csv`` (resumable), plans in ``out/plans``.

    A setting with ``planning_scenarios = K`` runs on ``planning[(path,
    K)]``; every run is single-threaded so that two side by side share
    the cores evenly.

    Returns
    -------
    rows, seconds
        Every row of the results table and the wall time of the runs.
    """
    specs = []
    for case, _, path in made:
        for s in solvers:
            p = planning.get((path, s.planning_scenarios or 0), path)
            specs.append(RunSpec(
                str(p), str(_eval_path(p)), s.solver,
                {**s.options, "time_limit": time_limit, "seed": seed,
                 "threads": 1}, s.label, case))

    def progress_line(i: int, total: int, r: dict[str, Any]) -> None:
        say(f"[{i}/{total}] {r['instance']} {r['label']}: {r['status']}, "
            f"{r['runtime']:.1f} s, realised mean {r['realised_mean']:.1f}")

    t0 = time.perf_counter()
    rows = run_grid(specs, out / "results.csv", plan_dir=out / "plans",
                    workers=workers or 2, progress=progress_line)
    return rows, time.perf_counter() - t0


def run_study(
    out: str | Path,
    study: Study | None = None,
    *,
    seed: int = 0,
    workers: int | None = None,
    progress: bool = True,
    say: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Run the whole reproduction into folder ``out``.

    Returns
    -------
    dict
        Paths of the tables and figures, timings and versions.
    """
    study = study or Study()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    made, timings = _make_instances(study, out, seed, workers,
                                         progress, say)
    planning, more = _planning_instances(study, made, seed, progress, say)
    timings.update(more)
    rows, timings["solve and evaluate"] = solve_cases(
        made, planning, study.solvers, study.time_limit, seed, out,
        workers, say)
    with atomic_write(out / "results.md", "w") as fh:
        fh.write(markdown_table(rows) + "\n")
    tables = {}
    for i, n in enumerate(study.targets):
        md = _table(rows, n, study.cases, study.solvers)
        nom = _nominal_line(rows, n, study.cases[0], study.solvers)
        path = out / f"table{3 + i}.md"
        with atomic_write(path, "w") as fh:
            fh.write(f"# Table {3 + i}: {n} targets, realised reward on "
                     "the evaluation trajectories\n\n" + md +
                     f"\n\nNominal reward ({_sigma(study.cases[0])} m "
                     "instance, reward of planned targets on the nominal "
                     "trajectory):\n\n" + nom + "\n")
        tables[n] = path
    t0 = time.perf_counter()
    figs = _figures(out, study, rows, made, seed, progress)
    timings["figures"] = time.perf_counter() - t0
    timings["total"] = time.perf_counter() - t_start
    info = {
        "command": "tasking-opt reproduce paper",
        "seed": seed,
        "study": {"targets": list(study.targets), "cases": list(study.cases),
                  "overrides": study.overrides,
                  "time_limit": study.time_limit},
        "versions": _versions(),
        "timings_s": {k: round(v, 1) for k, v in timings.items()},
        "tables": {str(k): str(v) for k, v in tables.items()},
        "figures": [str(f) for f in figs],
    }
    with atomic_write(out / "run.json", "w") as fh:
        json.dump(info, fh, indent=1)
    return info

