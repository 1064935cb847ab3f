"""SGP4 against the numerical force model: how far a TLE's two nominal
trajectories drift apart.

Usage: python benchmarks/bench_sgp4.py [--hours 24] [--degree 120]
       [--scenario models/fleet-tle.toml] [-o benchmarks/results/bench_sgp4.json]

For each TLE satellite of the scenario: the SGP4 trajectory (brahe's
``SGPPropagator``, what ``orbit.propagator = "sgp4"`` uses) and the
numerical propagation of the TLE's SGP4 state at the epoch with the
paper's force model (``orbit.propagator = "numerical"``; EGM2008
``--degree`` x ``--degree``, Harris-Priester drag, SRP, Sun, Moon,
relativity, RK4 10 s), both on the scenario's 10 s grid. Records the
position difference (norm, and radial / along-track / cross-track in the
SGP4 orbit's frame) at 1, 6, 12 and 24 h and its maximum, the along-track
difference as a timing offset (along-track / speed, what shifts a window),
and the wall time of each propagation.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from record import header, write

from tasking_opt.engine.orbit.initial import initial_state, rtn_basis
from tasking_opt.engine.orbit.propagate import propagate_eci
from tasking_opt.engine.orbit.sgp4 import sgp4_states
from tasking_opt.engine.scenario import load_scenario


def compare(member, degree: int) -> dict:
    """SGP4 and numerical trajectories of one TLE satellite, compared."""
    num_sc = member.replace(force=member.force.__class__(
        **{**member.force.__dict__, "gravity_degree": degree,
           "gravity_order": degree}))
    t0 = time.perf_counter()
    sgp = sgp4_states(member)
    t_sgp = time.perf_counter() - t0
    x0 = initial_state(member)  # the TLE's SGP4 state at the epoch
    t0 = time.perf_counter()
    num = propagate_eci(num_sc, x0[None])[0]
    t_num = time.perf_counter() - t0
    d = num[:, :3] - sgp[:, :3]
    rtn = np.einsum("tij,tj->ti", rtn_basis(sgp), d)
    speed = np.linalg.norm(sgp[:, 3:], axis=-1)
    grid = np.arange(sgp.shape[0]) * member.grid_step
    out = {"satellite": member.satellite, "tle": list(member.orbit.tle),
           "sgp4_s": round(t_sgp, 3), "numerical_s": round(t_num, 3),
           "start_difference_m": float(np.linalg.norm(d[0])),
           "max_difference_m": float(np.linalg.norm(d, axis=-1).max()),
           "at": {}}
    for h in (1, 6, 12, 24):
        i = int(np.searchsorted(grid, h * 3600.0))
        if i >= grid.size:
            continue
        out["at"][f"{h}h"] = {
            "norm_m": round(float(np.linalg.norm(d[i])), 1),
            "radial_m": round(float(rtn[i, 0]), 1),
            "along_track_m": round(float(rtn[i, 1]), 1),
            "cross_track_m": round(float(rtn[i, 2]), 1),
            "timing_s": round(float(abs(rtn[i, 1]) / speed[i]), 3)}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--hours", type=float, default=24.0)
    ap.add_argument("--degree", type=int, default=120)
    ap.add_argument("--scenario", type=Path,
                    default=Path("models/fleet-tle.toml"))
    ap.add_argument("-o", "--output", type=Path,
                    default=Path("benchmarks/results/bench_sgp4.json"))
    args = ap.parse_args()
    rec = header("sgp4")
    s = load_scenario(args.scenario, horizon=args.hours * 3600.0)
    rec["settings"] = {"hours": args.hours, "degree": args.degree,
                       "scenario": str(args.scenario),
                       "integrator": s.force.integrator, "step": s.force.step}
    rows = [compare(m, args.degree) for m in s.satellite_scenarios()
            if m.orbit.kind == "tle"]
    rec["satellites"] = rows
    last = f"{int(args.hours)}h"
    norms = [r["at"][last]["norm_m"] for r in rows if last in r["at"]]
    rec["summary"] = {f"difference_at_{last}_m": {
        "min": min(norms), "median": float(np.median(norms)),
        "max": max(norms)},
        "max_timing_s": max(r["at"][last]["timing_s"] for r in rows)}
    for r in rows:
        a = r["at"].get(last, {})
        print(f"{r['satellite']:>22}: start {r['start_difference_m']:.3f} m, "
              f"{last} {a.get('norm_m')} m (R {a.get('radial_m')}, "
              f"T {a.get('along_track_m')}, N {a.get('cross_track_m')}; "
              f"{a.get('timing_s')} s), sgp4 {r['sgp4_s']} s, numerical "
              f"{r['numerical_s']} s")
    write(args.output, rec)


if __name__ == "__main__":
    main()
