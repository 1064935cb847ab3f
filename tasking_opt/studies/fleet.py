"""The fleet study: a 4-satellite day under the paper's uncertainty cases.

Four sun-synchronous satellites at 500 km, the planes 90 deg apart (the
package's ``fleet.toml``, Walker 4/4/0), over one 24 h day and a seeded
set of WRS-2 targets, under position sigma 1000, 2500 and 5000 m. Per
case one fleet instance with K = 100 linearised planning scenarios (joint
draws of the four orbits) and M = 100 held-out joint evaluation draws;
the paper's planners and our deterministic ones plan on its first 10
scenarios (K = 10, as the paper), the robust ones on all 100. Every plan
is scored by the shared scorer on the held-out draws. Resumable like
``reproduce paper``: instances already written are reused, finished
solver runs are skipped.

Linearised draws keep the study within minutes on two cores: a full
120x120 propagation costs about 5 s per trajectory here, 1,320 of them per
run, while the linearised ensemble agrees with it to 2e-5 of the cells
(docs/scenarios-and-calibration.md).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from ..evaluate import realised_rewards
from ..exceptions import InvalidInstanceError
from ..io import atomic_write, read_evaluation, read_instance, read_plan, write
from .experiments import markdown_table
from .reproduce import (
    ROBUST_K,
    SOLVERS,
    SolverSetting,
    _eval_path,
    _sigma,
    _versions,
    solve_cases,
)

__all__ = ["FLEET_SOLVERS", "FleetStudy", "fleet_scenario_path",
           "fleet_table", "run_fleet_study"]

#: Planning scenarios of the rows that plan as the paper (the first K of
#: the instance's K = ROBUST_K draws).
PAPER_K = 10


def fleet_scenario_path() -> Path:
    """The fleet study's scenario file shipped inside the package."""
    return Path(str(resources.files("tasking_opt") / "data" / "fleet.toml"))


def _setting(label: str) -> SolverSetting:
    return next(s for s in SOLVERS if s.label == label)


#: The paper's planners as it ran them, ours, then the robust ones (their
#: backups may sit on another satellite).
FLEET_SOLVERS: tuple[SolverSetting, ...] = tuple(_setting(x) for x in (
    "graph (paper)", "milp pairwise (paper)",
    "mdp forward search d=3 (paper)", "milp strong, expected",
    "graph lagrangian", "greedy", "milp scenario + backups, K=100",
    "milp CVaR10 + backups, K=100",
))


@dataclass(frozen=True)
class FleetStudy:
    """Sizes and settings of one fleet study run.

    Parameters
    ----------
    targets
        WRS-2 targets (a seeded subset, the same in every case).
    cases
        Uncertainty cases of the fleet scenario (its ``[cases.*]`` names).
    overrides
        Scenario settings replaced for this run (a quick run shrinks them).
    time_limit
        Per solver run, s.
    solvers
        The planner settings, one table row each per case.
    scenario
        The fleet scenario file (default: the package's ``fleet.toml``).
    """

    targets: int = 600
    cases: tuple[str, ...] = ("sigma-1000m", "sigma-2500m", "sigma-5000m")
    overrides: dict[str, Any] = field(default_factory=dict)
    time_limit: float = 30.0
    solvers: tuple[SolverSetting, ...] = FLEET_SOLVERS
    scenario: Path | None = None

    @classmethod
    def quick(cls) -> FleetStudy:
        """A small version that runs in a few minutes on 2 cores."""
        return cls(
            targets=150,
            overrides={
                "horizon": 6 * 3600.0,
                "evaluation_scenarios": 40,
                "force_model": {
                    "gravity_degree": 20, "gravity_order": 20,
                    "integrator": "rk4", "step": 10.0,
                    "stm_gravity_degree": 8,
                },
            },
            time_limit=20.0,
        )

    @property
    def path(self) -> Path:
        """The scenario file the study reads."""
        return self.scenario or fleet_scenario_path()


def _fleet_case(study: FleetStudy, case: str, seed: int, path: Path,
                workers: int | None, progress: bool) -> dict[str, float]:
    """Generate one case's fleet instance (K = ROBUST_K linearised
    planning draws) and its evaluation set into ``path``."""
    from ..engine.fleet_generate import fleet_instance, generate_parts
    from ..engine.scenario import load_scenario

    sc = load_scenario(
        study.path, case=case, seed=seed,
        **{**study.overrides, "planning_scenarios": ROBUST_K,
           "targets": {"source": "wrs2", "count": study.targets}})
    timings: dict[str, float] = {}
    parts = generate_parts(sc, linear=True, evaluation_linear=True,
                           workers=workers, progress=progress,
                           timings=timings)
    inst, ev = fleet_instance(parts, sc)
    write(inst, path)
    write(ev, _eval_path(path))
    return timings


def _make_fleet_instances(
    study: FleetStudy, out: Path, seed: int, workers: int | None,
    progress: bool, say: Callable[[str], None],
) -> tuple[list[tuple[str, str, Path]], dict[tuple[Path, int], Path],
           dict[str, float]]:
    """Every case's K = ROBUST_K instance and its K = PAPER_K cut (the
    same collects and evaluation set, the first PAPER_K planning draws);
    ``[(case, label, K = 10 path)]``, ``{(path, ROBUST_K): K = 100 path}``
    and stage timings."""
    from ..engine.resample import with_planning

    inst_dir = out / "instances"
    inst_dir.mkdir(parents=True, exist_ok=True)
    made: list[tuple[str, str, Path]] = []
    planning: dict[tuple[Path, int], Path] = {}
    timings: dict[str, float] = {}
    for case in study.cases:
        stem = f"fleet-{study.targets}t-{case}"
        big = inst_dir / f"{stem}-k{ROBUST_K}.npz"
        small = inst_dir / f"{stem}.npz"
        try:
            reuse = all(read_instance(p).meta.seed == seed
                        for p in (big, small))
            read_evaluation(_eval_path(big))
            read_evaluation(_eval_path(small))
        except InvalidInstanceError:
            reuse = False
        if reuse:
            say(f"reusing {big} and {small}")
        else:
            say(f"generating {case}: {study.targets} targets, {ROBUST_K} "
                "planning + the evaluation linearised joint draws")
            t0 = time.perf_counter()
            _fleet_case(study, case, seed, big, workers, progress)
            inst, ev = read_instance(big), read_evaluation(_eval_path(big))
            cut, cut_ev = with_planning(inst, ev, inst.feasible[:, :PAPER_K],
                                        f"k{PAPER_K}")
            write(cut, small)
            write(cut_ev, _eval_path(small))
            timings[f"instance {case}"] = time.perf_counter() - t0
            say(f"wrote {big}: {inst.num_collects} collects, "
                f"{np.unique(inst.windows.target).size} of {study.targets} "
                "targets with a window")
        made.append((case, f"{study.targets} targets", small))
        planning[(small, ROBUST_K)] = big
    return made, planning, timings


def _cell(r: dict[str, str], key: str, fmt: str = "{:.1f}") -> str:
    v = r.get(key, "")
    return "-" if v in ("", None) else fmt.format(float(v))


def fleet_table(rows: Sequence[dict[str, str]], study: FleetStudy) -> str:
    """Markdown: one line per case and planner (the study's order), with
    the status, runtime, realised mean / sd / CVaR 10 % on the held-out
    joint draws, the nominal reward, the collects and the proven gap."""
    by = {(r["case"], r["label"]): r for r in rows}
    head = ["case", "planner", "K", "status", "runtime s", "realised mean",
            "sd", "CVaR 10 %", "nominal", "collects", "gap %"]
    lines = ["| " + " | ".join(head) + " |",
             "|---|---|" + "---:|" * (len(head) - 2)]
    for c in study.cases:
        for s in study.solvers:
            r = by.get((c, s.label))
            if r is None:
                continue
            gap = "" if r["gap"] in ("", None) else \
                f"{100 * float(r['gap']):.2f}"
            lines.append("| " + " | ".join([
                f"{_sigma(c)} m", s.label,
                str(s.planning_scenarios or PAPER_K), r["status"],
                _cell(r, "runtime"), _cell(r, "realised_mean"),
                _cell(r, "realised_sd"), _cell(r, "realised_cvar"),
                _cell(r, "nominal", "{:.0f}"), r["collects"], gap]) + " |")
    return "\n".join(lines)


def _fleet_figures(out: Path, study: FleetStudy,
                   rows: Sequence[dict[str, str]],
                   made: Sequence[tuple[str, str, Path]]) -> list[Path]:
    """Realised reward per planner and case; the lanes and the map of the
    best plan of the first case."""
    from .. import plots

    by = {(r["case"], r["label"]): r for r in rows if r["plan"]}
    data: dict[str, dict[str, np.ndarray]] = {}
    for case, _, path in made:
        inst = read_instance(path)
        ev = read_evaluation(_eval_path(path))
        panel = data.setdefault(f"{_sigma(case)} m", {})
        for s in study.solvers:  # the same box order in every panel
            r = by.get((case, s.label))
            if r is not None:
                panel[s.label] = realised_rewards(read_plan(r["plan"]), inst,
                                                  ev.feasible)
    sats = read_instance(made[0][2]).num_satellites
    figs = [plots.realised_distributions(
        data, out / "figures" / "realised_reward.png",
        title=f"Fleet of {sats}: realised reward on held-out joint "
        "trajectories")]
    case, _, path = made[0]
    best = [r for (c, _), r in by.items() if c == case]
    if best:
        r = max(best, key=lambda r: (float(r["realised_mean"] or 0),
                                     r["label"]))
        inst, plan = read_instance(path), read_plan(r["plan"])
        title = f"{_sigma(case)} m: {r['label']}"
        figs.append(plots.fleet_timeline(
            inst, plan, out / "figures" / "fleet_timeline.png", title=title))
        figs.append(plots.target_map(
            inst, plan, out / "figures" / "target_map.png",
            title=f"{title}, targets imaged and ground tracks"))
    return figs


def run_fleet_study(
    out: str | Path,
    study: FleetStudy | None = None,
    *,
    seed: int = 0,
    workers: int | None = None,
    progress: bool = True,
    say: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Run the fleet study into folder ``out``.

    Parameters
    ----------
    out
        Output folder: ``instances/``, ``plans/``, ``results.csv``,
        ``results.md``, ``table.md``, ``figures/``, ``run.json``.
    study
        Sizes and settings (default: :class:`FleetStudy`).
    seed
        Seed of the targets, the draws and the solvers.
    workers
        Local processes for generation and solver runs (default 2).
    progress, say
        Progress bars; where the progress lines go.

    Returns
    -------
    dict
        Paths of the table and figures, timings and versions (as
        ``run.json``).
    """
    study = study or FleetStudy()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    made, planning, timings = _make_fleet_instances(study, out, seed,
                                                    workers, progress, say)
    rows, timings["solve and evaluate"] = solve_cases(
        made, planning, study.solvers, study.time_limit, seed, out,
        workers, say)
    with atomic_write(out / "results.md", "w") as fh:
        fh.write(markdown_table(rows) + "\n")
    table = out / "table.md"
    with atomic_write(table, "w") as fh:
        fh.write(f"# Fleet study: {study.targets} targets, realised reward "
                 "on the held-out joint trajectories\n\n"
                 + fleet_table(rows, study) + "\n")
    t0 = time.perf_counter()
    figs = _fleet_figures(out, study, rows, made)
    timings["figures"] = time.perf_counter() - t0
    timings["total"] = time.perf_counter() - t_start
    info = {
        "command": "tasking-opt reproduce fleet",
        "seed": seed,
        "study": {"scenario": study.path.name, "targets": study.targets,
                  "cases": list(study.cases), "overrides": study.overrides,
                  "time_limit": study.time_limit,
                  "planning_scenarios": [PAPER_K, ROBUST_K]},
        "versions": _versions(),
        "timings_s": {k: round(v, 1) for k, v in timings.items()},
        "tables": {"fleet": str(table)},
        "figures": [str(f) for f in figs],
    }
    with atomic_write(out / "run.json", "w") as fh:
        json.dump(info, fh, indent=1)
    return info
