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
from tasking_opt.engine.scenario import default_scenario_path, load_scenario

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
from tasking_opt.engine.generate import generate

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
from tasking_opt.engine.synthetic import random_instance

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
from tasking_opt.studies.experiments import RunSpec, evaluation_path_for, markdown_table, run_grid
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

UNCERTAINTY = [
    new_markdown_cell(
        "# Orbit uncertainty and imaging windows\n\n"
        "How an initial-state error moves imaging windows: sampled "
        "trajectories around the nominal orbit (the linearised STM "
        "ensemble here, checked against full propagation in the tests), "
        "every target's windows in each, and the spread of window start "
        "times vs time since epoch -- the paper's Figures 1 and 2."),
    new_code_cell(SETUP),
    new_code_cell('''\\
import numpy as np

from tasking_opt.studies.reproduce import paper_scenario_path
from tasking_opt.engine.scenario import load_scenario

overrides = {"horizon": (6 if SMALL else 24) * 3600.0}
if SMALL:
    # the Table 1 terms at a lower gravity degree, for speed
    overrides["force_model"] = {
        "gravity_degree": 20, "gravity_order": 20, "drag": True, "srp": True,
        "sun": True, "moon": True, "relativity": True, "integrator": "rk4",
        "step": 10.0, "stm_gravity_degree": 8}
scenario = load_scenario(paper_scenario_path(), case="sigma-1000m", **overrides)
print(scenario.uncertainty)'''),
    new_markdown_cell(
        "## Sampled trajectories\n\nThe along-track error grows with "
        "time: the sampled positions spread out along the orbit."),
    new_code_cell('''\\
from tasking_opt.engine.generate import trajectories

sc = scenario.replace(planning_scenarios=5, evaluation_scenarios=10 if SMALL else 50)
traj = trajectories(sc, linear=True, progress=False)
dist = np.linalg.norm(traj.r[1:] - traj.r[0], axis=-1)  # (S, T) m
for h in (1, 3, 6, 12, 24):
    i = np.searchsorted(traj.t, h * 3600.0)
    if i < traj.t.size:
        print(f"{h:>2} h: position offset median {np.median(dist[:, i]) / 1e3:8.2f} km, "
              f"max {dist[:, i].max() / 1e3:8.2f} km")'''),
    new_markdown_cell("## Windows of one target in each trajectory"),
    new_code_cell('''\\
from tasking_opt.engine.access import find_windows
from tasking_opt.engine.targets import random_subset, wrs2_targets

targets = random_subset(wrs2_targets(), 60 if SMALL else 600, seed=0)
ws = find_windows(traj, targets.lat, targets.lon, targets.alt,
                  max_off_nadir=sc.sensor.max_off_nadir, min_elevation=sc.sensor.min_elevation)
nominal = ws[0]
whole = np.flatnonzero(~nominal.clipped_start & ~nominal.clipped_end)
last = int(whole[np.argmax(nominal.start[whole])])  # the latest whole window
t = int(nominal.target[last])
print(f"target {targets.id[t]}: nominal window {nominal.start[last]:.1f} .. {nominal.end[last]:.1f} s")
for k, w in enumerate(ws[1:6], 1):
    sel = (w.target == t) & (np.abs(w.start - nominal.start[last]) < 600)
    print(f"  trajectory {k}: " + ", ".join(f"{a:.1f} .. {b:.1f}" for a, b in zip(w.start[sel], w.end[sel])))'''),
    new_markdown_cell(
        "## Figures 1 and 2\n\nThe sd of window start times across "
        "sampled trajectories, binned by hours since epoch, for three of "
        "the paper's six cases (hollow markers: the paper's values after "
        "24 h)."),
    new_code_cell('''\\
from IPython.display import Image, display

from tasking_opt.studies.spread import spread_study, write_study

cases = ["sigma-100m", "sigma-1000m", "sigma-5000m"]
results = spread_study(paper_scenario_path(), cases=cases, targets=60 if SMALL else 600,
                       samples=20 if SMALL else 100, overrides=overrides, progress=False)
files = write_study(results, OUT, horizon=overrides["horizon"])
for f in files:
    if f.suffix == ".png":
        display(Image(f))'''),
]

FLEET = [
    new_markdown_cell(
        "# A fleet: four satellites, one plan\n\n"
        "A fleet scenario lists its satellites; here the Walker generator "
        "makes four sun-synchronous satellites at 500 km, the planes 90 deg "
        "apart (`models/fleet-walker.toml`). One scenario is one joint draw "
        "of every satellite's orbit; a plan is one time-ordered sequence "
        "per satellite, and a target's reward counts once across the fleet "
        "(docs/fleets.md)."),
    new_code_cell(SETUP),
    new_markdown_cell(
        "## 1. The fleet scenario\n\n"
        "`[walker]` takes a pattern `t/p/f`, an altitude and an inclination "
        "(`\"sun-synchronous\"` solves the J2 node rate for the mean Sun's); "
        "the top-level tables are every satellite's defaults. Other orbit "
        "inputs go in `[[satellites]]` entries:\n\n"
        "* a two-line element set, `orbit.tle = [line1, line2]`, propagated "
        "by SGP4, or by the numerical force model from the TLE's state at "
        "epoch with `orbit.propagator = \"numerical\"` "
        "(`models/fleet-tle.toml`, docs/engine.md on fidelity);\n"
        "* a Cartesian GCRF state at an epoch with a full 6x6 covariance "
        "`uncertainty.covariance` in RTN or GCRF, as an orbit-determination "
        "product gives it (`models/fleet-covariance.toml`); a matrix that is "
        "not symmetric positive semi-definite is refused with one line "
        "naming the satellite.\n\n"
        "Overrides shrink the day for a quick look."),
    new_code_cell('''\
from tasking_opt.engine.scenario import load_scenario

small_force = {"gravity_degree": 8, "gravity_order": 8, "integrator": "rk4",
               "step": 10.0, "stm_gravity_degree": 4}
scenario = load_scenario(
    Path("../models/fleet-walker.toml"),
    horizon=2 * 3600.0 if SMALL else 12 * 3600.0,
    evaluation_scenarios=20 if SMALL else 100,
    targets={"source": "wrs2", "count": 60 if SMALL else 600},
    **({"force_model": small_force} if SMALL else {}),
)
for name, member in zip(scenario.satellite_names, scenario.satellite_scenarios()):
    a, e, i, raan = member.orbit.elements[:4]
    print(f"{name}: a {a / 1e3:.1f} km, inclination {i:.2f} deg, RAAN {raan:.0f} deg, "
          f"position sigma per RTN axis {member.uncertainty.position_sigma[0]:.0f} m")'''),
    new_markdown_cell(
        "## 2. The fleet instance\n\n"
        "Each satellite is propagated, its windows found and its collects "
        "cut on its own; the parts are joined into one instance whose "
        "column `k` is joint draw `k`. The linearised ensemble keeps it "
        "quick (`tasking-opt generate ... --linear`)."),
    new_code_cell('''\
import numpy as np

from tasking_opt import write
from tasking_opt.cli._table import table
from tasking_opt.cli.info import instance_rows
from tasking_opt.engine.fleet_generate import generate_fleet

inst, ev = generate_fleet(scenario, linear=True, workers=2, progress=False)
write(inst, OUT / "fleet.npz")
write(ev, OUT / "fleet.eval.npz")
print(table(instance_rows(inst)))'''),
    new_markdown_cell("Per satellite: its windows, collects and mean p(collect)."),
    new_code_cell('''\
wp, cp = inst.satellite_window_ptr, inst.satellite_collect_ptr
rows = []
for s, name in enumerate(inst.satellites.name):
    mine = slice(cp[s], cp[s + 1])
    seen = np.unique(inst.windows.target[wp[s]:wp[s + 1]]).size
    rows.append((name, inst.satellites.orbit_source[s], seen, wp[s + 1] - wp[s],
                 cp[s + 1] - cp[s], f"{inst.p[mine].mean():.3f}"))
print(table(rows, ["satellite", "orbit", "targets seen", "windows", "collects", "p mean"]))'''),
    new_markdown_cell(
        "## 3. Plans for the fleet, scored on held-out joint draws\n\n"
        "The MILP plans all satellites at once with one reward per target; "
        "greedy takes the best next collect of any satellite."),
    new_code_cell('''\
from tasking_opt import score, solve

results = {}
rows = []
for label, (name, opts) in {
    "milp strong, expected": ("milp", {"formulation": "strong", "objective": "expected"}),
    "greedy (probability)": ("greedy", {"rule": "probability"}),
}.items():
    res = solve(inst, solver=name, time_limit=20 if SMALL else 120, seed=0, **opts)
    s = score(res.plan, inst, ev)
    results[label] = res
    per_sat = [len(q) for q in res.plan.sequences().values()]
    rows.append((label, res.status.value, round(res.runtime, 1), per_sat,
                 round(s.realised_mean, 1), round(s.realised_sd, 1), round(s.realised_cvar, 1)))
print(table(rows, ["planner", "status", "time s", "collects per satellite",
                   "realised mean", "sd", "CVaR 10 %"]))'''),
    new_markdown_cell(
        "## 4. The plan: one lane per satellite, and the map\n\n"
        "Grey bars are each satellite's nominal windows, ticks its planned "
        "collects coloured by p(collect). On the map each imaged target "
        "has the colour of the satellite that images it, with every "
        "satellite's nominal ground track."),
    new_code_cell('''\
from IPython.display import Image, display

from tasking_opt import plots

plan = results["milp strong, expected"].plan
display(Image(plots.fleet_timeline(inst, plan, OUT / "fleet_timeline.png")))
display(Image(plots.target_map(inst, plan, OUT / "fleet_map.png")))'''),
    new_markdown_cell(
        "## 5. For operators: the schedule and a Cesium scene\n\n"
        "One row per collect by satellite and start: UTC times, off-nadir "
        "angles and GCRF lines of sight from the nominal ephemeris. The "
        "CZML file opens in any Cesium viewer (drag it onto Cesium "
        "Sandcastle); `tasking-opt export` writes both from files."),
    new_code_cell('''\
from tasking_opt.export import schedule_rows, write_czml, write_schedule

sched = schedule_rows(inst, plan)
cols = ["satellite", "target", "start_utc", "duration_s", "off_nadir_start_deg", "p_collect"]
print(table([[r[c] for c in cols] for r in sched[:8]], cols))
print(f"... {len(sched)} collects")
print(write_schedule(inst, plan, OUT / "schedule.csv"))
czml = write_czml(inst, plan, OUT / "plan.czml")
print(czml, f"{czml.stat().st_size / 1e3:.0f} kB")'''),
]


def write(name: str, cells: list) -> None:
    nb = new_notebook(cells=cells)
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                 "language": "python"}
    nbformat.write(nb, HERE / f"{name}.ipynb")


if __name__ == "__main__":
    write("01_quickstart", QUICKSTART)
    write("02_orbit_uncertainty", UNCERTAINTY)
    write("03_solver_comparison", COMPARISON)
    write("04_fleet", FLEET)
