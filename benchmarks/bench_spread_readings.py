"""Figure 1 against the paper, reading by reading.

Our window start-time spread at 24 h grows in proportion to sigma; the
paper's six values do not. This study computes our six values (23-24 h
bin, sigma 1 m .. 5 km) under each reading of the paper that could explain
the difference, fits each reading's free parameter by least squares on
log(ours / paper) and prints the rms log error:

  (a) window starts read on a time grid of step h (a coarse edge search),
  (b) initial velocity errors (sigma * mean motion, or a fixed m/s),
  (c) the axis split (sigma per axis, ECI axes, a free scale),
  (d) the statistic over the bin (median, whole day, the authors' pooled sd),

and combinations. All cases share one set of standard normal draws and one
state transition matrix (linearised ensemble, paper.toml force model).
The last part splits the draws into groups of 10 (the authors propagated
10 orbits per case) to show how much a 10-draw estimate scatters.

    nice -n 5 python benchmarks/bench_spread_readings.py [--targets 600]
        [--samples 100] [-o benchmarks/results/spread_readings.json]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from record import header, write

from tasking_opt.engine.access import WindowSet, find_windows
from tasking_opt.engine.scenario import GM_EARTH, load_scenario
from tasking_opt.studies.spread import (
    PAPER_FIGURE1_24H,
    binned_spread,
    grid_starts,
    pooled_spread,
    rms_log_error,
    start_spread,
)

ROOT = Path(__file__).resolve().parents[1]
SIGMAS = tuple(PAPER_FIGURE1_24H)
PAPER = np.array([PAPER_FIGURE1_24H[s] for s in SIGMAS])
#: edge grid steps tried for readings (a), s
STEPS = (0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0, 1.5, 2.0, 3.0)
#: fixed velocity sds tried for reading (b), m/s per axis
FIXED_V = (0.001, 0.003, 0.01)


class Ensemble:
    """Nominal orbit, STM and targets, shared by every reading."""

    def __init__(self, targets: int, samples: int) -> None:
        from tasking_opt.engine.generate import load_targets
        from tasking_opt.engine.orbit.frames import grid_rotations, time_grid
        from tasking_opt.engine.orbit.initial import (
            initial_state,
            rtn_basis,
            scenario_streams,
        )
        from tasking_opt.engine.orbit.linear import transition_matrices
        from tasking_opt.engine.orbit.propagate import (
            propagate_eci,
            to_trajectories,
        )

        self.sc = load_scenario(ROOT / "models" / "paper.toml",
                                targets={"source": "wrs2", "count": targets})
        _, eval_ss, target_ss = scenario_streams(self.sc.seed)
        self.tg = load_targets(self.sc, target_ss)
        self.x0 = initial_state(self.sc)
        self.rot = grid_rotations(self.sc.orbit.epoch, time_grid(
            self.sc.horizon, self.sc.grid_step))
        self.nom = propagate_eci(self.sc, self.x0[None])[0]
        self.phi, _ = transition_matrices(self.sc, self.x0)
        self.basis = rtn_basis(self.x0)
        # the study's draws: the scenario's evaluation stream
        self.z = np.random.default_rng(eval_ss).standard_normal((samples, 6))
        self.n = math.sqrt(GM_EARTH / self.sc.orbit.elements[0] ** 3)
        self._to_traj = to_trajectories
        self.nominal = self.windows(self.nom[None])[0]

    def windows(self, x: np.ndarray) -> list[WindowSet]:
        traj = self._to_traj(self.sc, x, self.rot)
        return find_windows(traj, self.tg.lat, self.tg.lon, self.tg.alt,
                            max_off_nadir=self.sc.sensor.max_off_nadir,
                            min_elevation=self.sc.sensor.min_elevation,
                            tol=1e-3)

    def samples(self, sigma_axis: float, vel_axis: float, frame: str
                ) -> list[WindowSet]:
        """Windows of every draw for per-axis sds (m, m/s) in a frame."""
        from tasking_opt.engine.orbit.linear import curvilinear

        dev = self.z * np.array([sigma_axis] * 3 + [vel_axis] * 3)
        if frame == "rtn":
            dev = np.concatenate([dev[:, :3] @ self.basis,
                                  dev[:, 3:] @ self.basis], axis=1)
        dx = np.einsum("tij,kj->kti", self.phi, dev)
        r, v = curvilinear(self.nom, dx)
        return self.windows(np.concatenate([r, v], axis=-1))


def last_bin(nominal: WindowSet, samples: list[WindowSet], horizon: float,
             step: float = 0.0, stat: str = "window-mean") -> float:
    """The 23-24 h value of one statistic, starts read on a grid of step."""
    nom = grid_starts(nominal, step)
    ws = [grid_starts(w, step) for w in samples]
    if stat == "pooled":
        return float(pooled_spread(nom, ws, horizon)[1][-1])
    sp = start_spread(nom, ws)
    if stat == "day-mean":
        ok = sp.complete & np.isfinite(sp.sd)
        return float(sp.sd[ok].mean())
    if stat == "window-median":
        ok = sp.complete & np.isfinite(sp.sd) & (
            sp.start >= horizon - 3600.0)
        return float(np.median(sp.sd[ok]))
    return float(binned_spread(sp, horizon)[1][-1])


def row(reading: str, parameter: str, values: list[float]) -> dict:
    return {"reading": reading, "parameter": parameter,
            "values_s": [round(v, 5) for v in values],
            "rms_log_error": round(rms_log_error(values, PAPER), 4)}


def best_of(reading: str, fmt: str, trials: dict[float, list[float]]
            ) -> dict:
    """The trial with the smallest rms log error, and the whole curve."""
    errs = {p: rms_log_error(v, PAPER) for p, v in trials.items()}
    p = min(errs, key=lambda k: errs[k])
    out = row(reading, fmt.format(p), trials[p])
    out["fit"] = {f"{k:g}": round(e, 4) for k, e in errs.items()}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=600)
    ap.add_argument("--samples", type=int, default=100)
    ap.add_argument("-o", "--output", type=Path, default=ROOT / "benchmarks"
                    / "results" / "spread_readings.json")
    args = ap.parse_args(argv)
    record = header("bench_spread_readings.py: the paper's Figure 1 at 24 h "
                    "under each reading of its method")
    t0 = time.perf_counter()
    ens = Ensemble(args.targets, args.samples)
    hz = ens.sc.horizon
    nominal = ens.nominal
    r3 = math.sqrt(3.0)
    runs: dict[str, dict[int, list[WindowSet]]] = {}

    def run(key: str, frame: str, axis: float, vel) -> None:
        runs[key] = {s: ens.samples(s * axis, vel(s), frame) for s in SIGMAS}
        print(f"  {key}: {time.perf_counter() - t0:.0f} s", flush=True)

    run("ours", "rtn", 1 / r3, lambda s: 0.0)
    run("per-axis", "rtn", 1.0, lambda s: 0.0)
    run("eci", "eci", 1 / r3, lambda s: 0.0)
    run("mean-motion", "rtn", 1 / r3, lambda s: s / r3 * ens.n)
    # the authors' notebooks: 5 m/s with 5000 m, both split over ECI axes
    run("authors", "eci", 1 / r3, lambda s: s / r3 * 1e-3)
    for v in FIXED_V:
        run(f"fixed-{v:g}", "rtn", 1 / r3, lambda s, v=v: v)

    def six(key: str, step: float = 0.0, stat: str = "window-mean"
            ) -> list[float]:
        return [last_bin(nominal, runs[key][s], hz, step, stat)
                for s in SIGMAS]

    ours = six("ours")
    k = float(np.exp(np.mean(np.log(PAPER / np.array(ours)))))
    rows = [
        row("ours: RTN, sigma = rms of the 3-D error, velocity exact, exact "
            "edges, mean of the window sds", "-", ours),
        best_of("(a) starts on a grid of step h", "h = {:g} s",
                {h: six("ours", h) for h in STEPS}),
        row("(b) velocity sd = sigma * mean motion per axis", "-",
            six("mean-motion")),
        best_of("(b) fixed velocity sd per axis", "{:g} m/s",
                {v: six(f"fixed-{v:g}") for v in FIXED_V}),
        row("(c) sigma per axis", "-", six("per-axis")),
        row("(c) ECI axes (sigma total)", "-", six("eci")),
        row("(c) free scale k on ours", f"k = {k:.3f}",
            [k * v for v in ours]),
        row("(d) median of the window sds, 23-24 h", "-",
            six("ours", stat="window-median")),
        row("(d) mean of the window sds over the whole day", "-",
            six("ours", stat="day-mean")),
        row("(d) pooled sd of all start differences (authors' code)", "-",
            six("ours", stat="pooled")),
        best_of("(a)+(d) grid of step h, pooled sd", "h = {:g} s",
                {h: six("ours", h, "pooled") for h in STEPS}),
        best_of("(a)+(b)+(c)+(d) authors' code: ECI, velocity sigma/1000 "
                "per s, grid h, pooled", "h = {:g} s",
                {h: six("authors", h, "pooled") for h in STEPS}),
    ]
    fit = six("ours", 1.0, "pooled")
    rows.append(row("variant sigma-1000m-paper-fit: 1 s grid, pooled sd",
                    "h = 1 s", fit))
    # ten-draw estimates: how far from the all-draw value a case lands
    groups = max(1, args.samples // 10)
    scatter = []
    for s in SIGMAS:
        vals = [last_bin(nominal, runs["ours"][s][10 * g:10 * g + 10], hz,
                         1.0, "pooled") for g in range(groups)]
        scatter.append(float(np.std(np.log(vals), ddof=1)))
    resid = np.log(PAPER / np.array(fit))
    record.update({
        "targets": args.targets, "samples": args.samples,
        "nominal_windows": len(nominal),
        "sigmas_m": list(SIGMAS), "paper_s": PAPER.tolist(),
        "rows": rows,
        "ten_draw_scatter": {
            "groups": groups,
            "sd_of_log_value": [round(x, 3) for x in scatter],
            "paper_log_residual_of_variant": [round(x, 3) for x in resid],
        },
        "wall_s": round(time.perf_counter() - t0, 1),
    })
    write(args.output, record)
    print(f"\n{'reading':72s} {'parameter':11s} " + " ".join(
        f"{s:>7g}m" for s in SIGMAS) + "  rms log")
    print(f"{'paper':72s} {'':11s} " + " ".join(f"{v:8.4g}" for v in PAPER))
    for r in rows:
        print(f"{r['reading'][:72]:72s} {r['parameter']:11s} " + " ".join(
            f"{v:8.4g}" for v in r["values_s"]) + f"  {r['rms_log_error']:.3f}")
    print("\n10-draw scatter, sd of log value:", " ".join(
        f"{x:.2f}" for x in scatter))
    print("paper's log residual (variant):  ", " ".join(
        f"{x:+.2f}" for x in resid))
    print(f"wrote {args.output} ({record['wall_s']} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
