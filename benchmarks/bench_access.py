"""Speed and memory of the window search (targets: 17,000 x 110 in < 10 min).

Usage: python benchmarks/bench_access.py [--targets 1200 17000]
       [--trajectories 110] [--hours 24] [--step 10] [--max-off-nadir 50]

Targets are the WRS-2 land/coast scenes (all of them for the large case, a
seeded random subset otherwise). Trajectories are cheap closed-form
two-body circular orbits at 550 km, 97.6 deg, each with a small random
change of altitude (sd 100 m), orbit phase (sd 1 km along track) and
inclination (sd 1e-4 deg) so that their windows differ as Monte Carlo
samples' do: propagation is not what is measured here. Prints, per case,
the wall time of :func:`tasking_opt.engine.access.find_windows`, windows per
trajectory, mean window duration and the peak memory traced during the
search (tracemalloc; numpy reports its buffers to it). The search is
single-threaded; on a shared machine compare its CPU seconds too.
"""

from __future__ import annotations

import argparse
import math
import resource
import time
import tracemalloc

import numpy as np

from tasking_opt.engine.access import find_windows
from tasking_opt.engine.orbit.trajectory import OMEGA_EARTH, Trajectories
from tasking_opt.engine.targets import land_scenes, random_subset

GM = 3.986004418e14


def perturbed_circular_orbits(
    n: int, hours: float, step: float, seed: int = 0
) -> Trajectories:
    """``n`` two-body circular orbits near 550 km / 97.6 deg, ECEF."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, hours * 3600.0 + step / 2, step)
    th = OMEGA_EARTH * t
    rot = np.zeros((t.size, 3, 3))
    rot[:, 0, 0] = rot[:, 1, 1] = np.cos(th)
    rot[:, 0, 1], rot[:, 1, 0] = np.sin(th), -np.sin(th)
    rot[:, 2, 2] = 1.0
    r = np.empty((n, t.size, 3))
    v = np.empty((n, t.size, 3))
    for s in range(n):
        a = 6378137.0 + 550e3 + rng.normal(0.0, 100.0)
        inc = math.radians(97.6 + rng.normal(0.0, 1e-4))
        mm = math.sqrt(GM / a**3)
        u = mm * t + rng.normal(0.0, 1000.0) / a
        p = np.array([1.0, 0.0, 0.0])
        q = np.array([0.0, math.cos(inc), math.sin(inc)])
        r_eci = a * (np.cos(u)[:, None] * p + np.sin(u)[:, None] * q)
        v_eci = a * mm * (-np.sin(u)[:, None] * p + np.cos(u)[:, None] * q)
        r[s] = np.einsum("tij,tj->ti", rot, r_eci)
        v[s] = np.einsum("tij,tj->ti", rot, v_eci)
        v[s] -= np.cross([0.0, 0.0, OMEGA_EARTH], r[s])
    return Trajectories(t, r, v, rot, "2024-06-01T00:00:00Z")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--targets", type=int, nargs="+", default=[1200, 17000])
    ap.add_argument("--trajectories", type=int, default=110)
    ap.add_argument("--hours", type=float, default=24.0)
    ap.add_argument("--step", type=float, default=10.0)
    ap.add_argument("--max-off-nadir", type=float, default=50.0)
    args = ap.parse_args()

    t0 = time.perf_counter()
    traj = perturbed_circular_orbits(args.trajectories, args.hours, args.step)
    print(
        f"{traj.num_trajectories} trajectories x {traj.t.size} epochs "
        f"built in {time.perf_counter() - t0:.1f} s"
    )
    t0 = time.perf_counter()
    scenes = land_scenes().to_targets()
    print(f"{len(scenes)} WRS-2 land/coast scenes in "
          f"{time.perf_counter() - t0:.1f} s")

    print(f"{'targets':>8} {'wall s':>8} {'cpu s':>8} {'windows/traj':>13} "
          f"{'mean dur s':>10} {'peak MiB':>9}")
    for n in args.targets:
        targets = (
            scenes if n >= len(scenes) else random_subset(scenes, n, seed=0)
        )
        tracemalloc.start()
        t0, c0 = time.perf_counter(), time.process_time()
        ws = find_windows(
            traj, targets.lat, targets.lon, targets.alt,
            max_off_nadir=args.max_off_nadir,
        )
        dt, cpu = time.perf_counter() - t0, time.process_time() - c0
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        counts = np.array([len(w) for w in ws])
        dur = np.concatenate([w.duration for w in ws]).mean()
        print(f"{len(targets):>8} {dt:>8.1f} {cpu:>8.1f} "
              f"{counts.mean():>13.0f} "
              f"{dur:>10.1f} {peak / 2**20:>9.0f}")
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**10
    print(f"process peak RSS {rss:.0f} MiB")


if __name__ == "__main__":
    main()
