"""Write the research notebooks (run from the repository root).

The notebooks are kept as cell lists here so that their source is reviewed
like code; ``python notebooks/build_notebooks.py`` rewrites the ``.ipynb``
files without outputs. The test suite executes each one on a small size.
"""

from __future__ import annotations

from pathlib import Path

import nbformat
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

HERE = Path(__file__).parent

SETUP = '''\
import os
from pathlib import Path

# The test suite sets TASKING_OPT_NB_SMALL=1 to run every notebook quickly.
SMALL = os.environ.get("TASKING_OPT_NB_SMALL") == "1"
OUT = Path(os.environ.get("TASKING_OPT_NB_OUT", "out/notebooks"))
OUT.mkdir(parents=True, exist_ok=True)
print("small run" if SMALL else "full run", "->", OUT)'''

QUICKSTART = [
    new_markdown_cell(
        "# Quick start: scenario -> instance -> plans -> evaluation\n\n"
        "The whole pipeline of `tasking_opt` on the embedded default "
        "scenario: a 550 km polar orbit, the Table 1 force model (20x20 "
        "gravity here), sampled initial-state errors, windows, collects, "
        "several planners, and the realised reward of each plan on "
        "held-out sampled trajectories."),
    new_code_cell(SETUP),
    new_markdown_cell(
        "## 1. The scenario\n\nA scenario is a TOML file; overrides "
        "shrink it for a quick look."),
    new_code_cell('''\
from tasking_opt.scenario import default_scenario_path, load_scenario

scenario = load_scenario(
    default_scenario_path(),
    horizon=2 * 3600.0 if SMALL else 6 * 3600.0,
    planning_scenarios=10,
    evaluation_scenarios=20 if SMALL else 100,
    targets={"source": "wrs2", "count": 80 if SMALL else 400},
)
print(scenario.orbit)
print(scenario.uncertainty)
print(scenario.sensor)'''),
    new_markdown_cell(
        "## 2. The instance\n\nThe engine propagates the nominal and the "
        "sampled trajectories (processes in parallel), finds every "
        "target's windows in each, cuts collects from the nominal windows "
        "and records in which sampled trajectories each collect is still "
        "feasible. The planners get the instance; the evaluation set is "
        "held out."),
    new_code_cell('''\
from tasking_opt import write
from tasking_opt.cli._table import table
from tasking_opt.cli.info import instance_rows
from tasking_opt.generate import generate

inst, ev = generate(scenario, workers=2, progress=False)
write(inst, OUT / "quickstart.npz")
write(ev, OUT / "quickstart.eval.npz")
print(table(instance_rows(inst)))'''),
    new_markdown_cell(
        "## 3. Plans\n\n`solve` is the one entry point; every plan is "
        "re-scored by the shared scorer."),
    new_code_cell('''\
from tasking_opt import score, solve

settings = {
    "greedy (earliest)": ("greedy", {}),
    "greedy (probability)": ("greedy", {"rule": "probability"}),
    "milp strong, expected": ("milp", {"formulation": "strong", "objective": "expected"}),
    "milp strong, scenario": ("milp", {"formulation": "strong", "objective": "scenario"}),
    "graph lagrangian": ("graph", {"method": "lagrangian", "weights": "expected"}),
    "mdp depth 2": ("mdp", {"depth": 2}),
}
results = {}
rows = []
for label, (name, opts) in settings.items():
    res = solve(inst, solver=name, time_limit=60, seed=0, **opts)
    s = score(res.plan, inst, ev)
    results[label] = res
    rows.append((label, res.status.value, round(res.runtime, 2), s.nominal,
                 round(s.expected, 1), round(s.realised_mean, 1), round(s.realised_sd, 1)))
print(table(rows, ["planner", "status", "time s", "nominal", "expected", "mean", "sd"]))'''),
    new_markdown_cell(
        "## 4. Look at a plan\n\nGrey bars are nominal windows, dots the "
        "collects coloured by their feasibility probability, stars the "
        "planned collects."),
    new_code_cell('''\
from IPython.display import Image, display

from tasking_opt import plots

best = results["milp strong, scenario"]
display(Image(plots.plan_timeline(inst, best.plan, OUT / "timeline.png")))
display(Image(plots.target_map(inst, best.plan, OUT / "map.png")))'''),
]

COMPARISON = [
    new_markdown_cell(
        "# Solver comparison\n\nEvery solver on the same instances, "
        "scored by the shared scorer on held-out trajectories: the "
        "`compare` machinery (resumable CSV, local processes or Dask) from "
        "Python. Uses the committed default instance in `instances/`, plus "
        "a synthetic day."),
    new_code_cell(SETUP),
    new_code_cell('''\
from tasking_opt import read_evaluation, read_instance, write
from tasking_opt.synthetic import random_instance

shipped = Path("../instances/default/default-150t-s0.npz")
paths = []
if shipped.exists():
    paths.append(shipped)
inst, ev = random_instance(80 if SMALL else 1200, horizon=(3 if SMALL else 24) * 3600.0, seed=0)
write(inst, OUT / "synthetic.npz")
write(ev, OUT / "synthetic.eval.npz")
paths.append(OUT / "synthetic.npz")
for p in paths:
    i = read_instance(p)
    print(p.name, i.num_targets, "targets", i.num_collects, "collects")'''),
    new_code_cell('''\
from tasking_opt.experiments import RunSpec, evaluation_path_for, markdown_table, run_grid
from IPython.display import Markdown, display

solvers = [
    ("greedy", {"rule": "probability"}, "greedy-p"),
    ("milp", {"formulation": "pairwise", "objective": "expected"}, "milp-pairwise"),
    ("milp", {"formulation": "strong", "objective": "expected"}, "milp-strong"),
    ("milp", {"formulation": "strong", "objective": "scenario"}, "milp-scenario"),
    ("graph", {"method": "lagrangian", "weights": "expected"}, "graph-lagrangian"),
    ("mdp", {"depth": 2 if SMALL else 3}, "mdp"),
    ("mcts", {}, "mcts"),
]
specs = [
    RunSpec(str(p), str(evaluation_path_for(p)), name, {**opts, "time_limit": 60, "seed": 0}, label)
    for p in paths for name, opts, label in solvers
]
rows = run_grid(specs, OUT / "comparison.csv", plan_dir=OUT / "plans", workers=1)
display(Markdown(markdown_table(rows)))'''),
    new_code_cell('''\
from tasking_opt import plots, read_plan
from tasking_opt.evaluate import realised_rewards

data = {}
for p in paths:
    inst, ev = read_instance(p), read_evaluation(evaluation_path_for(p))
    data[p.stem] = {
        r["label"]: realised_rewards(read_plan(r["plan"]), inst, ev.feasible)
        for r in rows if r["instance"] == p.stem
    }
from IPython.display import Image
Image(plots.realised_distributions(data, OUT / "distributions.png"))'''),
]


def write(name: str, cells: list) -> None:
    nb = new_notebook(cells=cells)
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nbformat.write(nb, HERE / f"{name}.ipynb")


if __name__ == "__main__":
    write("01_quickstart", QUICKSTART)
    write("03_solver_comparison", COMPARISON)
