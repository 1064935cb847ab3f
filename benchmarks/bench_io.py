"""Load time of a large instance file (target: 100,000 collects < 1 s).

Usage: python benchmarks/bench_io.py [--collects 100000]

Builds a synthetic 24 h instance with at least the requested number of
collects, writes it once, then times :func:`tasking_opt.io.read_instance`
(parsing plus every validation check) over several runs and prints the
median, the file size and the sizes.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from tasking_opt import io
from tasking_opt.engine.synthetic import random_instance


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--collects", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    # about 22 collects per target on a synthetic day
    targets = max(10, args.collects // 22)
    t0 = time.perf_counter()
    while True:
        inst, _ = random_instance(targets, horizon=86400.0, seed=0)
        if inst.num_collects >= args.collects:
            break
        targets = int(targets * 1.1) + 1
    build = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "big.npz"
        t0 = time.perf_counter()
        io.write(inst, path)
        write = time.perf_counter() - t0
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            again = io.read_instance(path)
            times.append(time.perf_counter() - t0)
        assert again == inst
        size = path.stat().st_size
    print(f"targets            {inst.num_targets:>12,}")
    print(f"windows            {inst.num_windows:>12,}")
    print(f"collects           {inst.num_collects:>12,}")
    print(f"transition entries {inst.transitions.num_entries:>12,}")
    print(f"file size          {size / 2**20:>12.1f} MiB")
    print(f"build (synthetic)  {build:>12.2f} s")
    print(f"write              {write:>12.3f} s")
    print(f"read median        {statistics.median(times):>12.3f} s "
          f"(min {min(times):.3f}, max {max(times):.3f}, n={len(times)})")


if __name__ == "__main__":
    main()
