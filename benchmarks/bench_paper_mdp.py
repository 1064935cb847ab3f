"""The paper's MDP as the paper ran it: which difference explains the gap.

Our ``mdp depth=3`` keeps far more realised reward at 600 targets / 1000 m
than the paper's MDP did (Table 3: 382). The paper's notebook ran
``mdp_forward_search(..., horizon=4000, gamma=0.7, search_depth=1)`` of
SatelliteTasking.jl (commit ae41297). Its code differs from ours in four
rules, each an option of our ``mdp``:

* ``depth=1`` -- the notebook's search depth;
* ``value=state`` -- a state is worth the reward of the collected targets
  minus that of the others, so at depth 1 every action ties and the
  earliest is taken;
* ``probability=one`` -- ``compute_collect_probability`` returns 1;
* ``actions=paper`` -- actions within 7200 s (hard-coded, whatever horizon
  it is given).

Its action lists also keep targets already collected (only the last
collect's target is left out), so its plan repeats targets, and its
scorer counts a target once if any of its collects is feasible. Our plans
allow one collect per window, so that walk is run here by itself
(``paper_walk``) and scored with the paper's rule.

Each rule runs alone on our ``mdp depth=3`` (``actions=paper`` at depths 1
and 2: its 7200-s look-ahead makes depth 3 cost ~2 s a step), then
together; every plan is scored on the evaluation set (mean and sd of
realised reward).

    python benchmarks/bench_paper_mdp.py [--instance STEM] [--only "NAME;..."]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np
from record import header, write

from tasking_opt.evaluate import score
from tasking_opt.instance import EvaluationSet, Instance
from tasking_opt.io import read_evaluation, read_instance
from tasking_opt.solvers import solve
from tasking_opt.solvers.mdp import PAPER_HORIZON, ActionModel

OUT = Path(__file__).parent / "results" / "bench_paper_mdp.json"
STUDY = Path("/work/runs/paper/instances/paper-600t-sigma-1000m.npz")
FALLBACK = Path("/work/inst/paper-600t-1000m.npz")

#: name -> mdp options; depth 3 unless named
VARIANTS: dict[str, dict[str, Any]] = {
    "ours (depth 3)": {},
    "depth=1": {"depth": 1},
    "value=state": {"value": "state"},
    "probability=one": {"probability": "one"},
    # the 7200-s look-ahead holds ~2,900 actions a state: depth 3 takes
    # ~2 s a step with its levels capped, so it runs at depths 1 and 2
    "actions=paper (depth 1)": {"actions": "paper", "depth": 1},
    "actions=paper (depth 2)": {"actions": "paper", "depth": 2},
    "value=state + probability=one": {"value": "state",
                                      "probability": "one"},
    "all four (depth 1, the paper's run)": {
        "depth": 1, "value": "state", "probability": "one",
        "actions": "paper"},
    "value=state + probability=one + actions=paper (depth 2)": {
        "depth": 2, "value": "state", "probability": "one",
        "actions": "paper"},
}


def paper_walk(inst: Instance) -> list[int]:
    """The paper's depth-1 forward search, its rules written out: from the
    earliest collect (not taken), take the earliest collect that may follow
    the last one within 7200 s and images another target than the last
    one, until none is left. Targets may repeat, windows too."""
    am = ActionModel(inst, PAPER_HORIZON)
    tgt = inst.collects.target
    last = int(inst.by_start[0])
    plan: list[int] = []
    while True:
        cand = am.candidates(last)
        cand = cand[tgt[cand] != tgt[last]]
        if cand.size == 0:
            return plan
        last = int(cand[0])  # time order: the first of equal values
        plan.append(last)


def any_feasible(inst: Instance, plan: list[int],
                 feasible: np.ndarray) -> np.ndarray:
    """Realised reward per scenario by the paper's scorer: a target counts
    once if any of its planned collects is feasible."""
    idx = np.asarray(plan, dtype=np.int64)
    tgt = inst.collects.target[idx]
    hit = np.zeros((inst.num_targets, feasible.shape[1]), dtype=bool)
    np.logical_or.at(hit, tgt, feasible[idx])
    return inst.targets.reward.astype(float) @ hit


def run(inst: Instance, ev: EvaluationSet, only: set[str] | None
        ) -> list[dict[str, Any]]:
    rows = []
    for name, opts in VARIANTS.items():
        if only and name not in only:
            continue
        t = time.perf_counter()
        res = solve(inst, "mdp", **opts)
        s = score(res.plan, inst, ev)
        rows.append({"variant": name, "options": opts,
                     "runtime_s": round(time.perf_counter() - t, 2),
                     "collects": len(res.plan), "nominal": s.nominal,
                     "expected": round(s.expected, 2),
                     "realised_mean": round(s.realised_mean, 2),
                     "realised_sd": round(s.realised_sd, 2)})
        print(f"{name:40s} {rows[-1]['runtime_s']:7.1f} s  "
              f"nominal {s.nominal:6.1f}  realised {s.realised_mean:6.1f}"
              f" / {s.realised_sd:5.1f}", flush=True)
    if not only or "paper walk" in only:
        t = time.perf_counter()
        plan = paper_walk(inst)
        r = any_feasible(inst, plan, ev.feasible)
        nominal = float(inst.targets.reward[np.unique(
            inst.collects.target[plan])].sum())
        rows.append({"variant": "paper walk (repeats, paper's scorer)",
                     "runtime_s": round(time.perf_counter() - t, 2),
                     "collects": len(plan), "nominal": nominal,
                     "distinct_targets": int(np.unique(
                         inst.collects.target[plan]).size),
                     "realised_mean": round(float(r.mean()), 2),
                     "realised_sd": round(float(r.std(ddof=1)), 2)})
        print(f"{'paper walk (repeats, paper scorer)':40s} "
              f"{rows[-1]['runtime_s']:7.1f} s  nominal {nominal:6.1f}  "
              f"realised {r.mean():6.1f} / {r.std(ddof=1):5.1f}", flush=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instance", type=Path, default=None,
                    help="instance .npz (its .eval.npz beside it)")
    ap.add_argument("--only", default="", help="variant names, semicolon-"
                    "separated (and 'paper walk')")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    path = args.instance or (STUDY if STUDY.exists() else FALLBACK)
    rec = header("bench_paper_mdp")
    inst = read_instance(path)
    ev = read_evaluation(str(path).removesuffix(".npz") + ".eval.npz")
    print(f"{path}: {inst.num_targets} targets, {inst.num_collects} "
          f"collects, K = {inst.num_scenarios}, M = {ev.num_scenarios}")
    only = {s.strip() for s in args.only.split(";") if s.strip()} or None
    rec.update({"instance": str(path), "targets": inst.num_targets,
                "collects": inst.num_collects,
                "rows": run(inst, ev, only)})
    if args.out.exists() and only:
        # a partial run adds its rows to the record
        import json
        old = json.loads(args.out.read_text())
        keep = [r for r in old.get("rows", [])
                if r["variant"] not in {x["variant"] for x in rec["rows"]}]
        rec["rows"] = keep + rec["rows"]
    write(args.out, rec)


if __name__ == "__main__":
    main()
