"""How far the Lagrangian bound is from the relaxation's least one:
``graph`` with ``dual="subgradient"`` against ``dual="colgen"`` (column
generation over the day's exact blocks after the subgradient), whose
master LP certifies ``lp <= min L <= bound``.

Usage::

    python benchmarks/bench_dual.py --instance out/paper-1200t-5000m.npz \\
        --synthetic dense60-s0 dense60-s1 --limit 120 \\
        -o benchmarks/results/bench_dual.json

``dense60-sN`` is ``random_instance(60, horizon=1800, seed=N,
reward="random")`` (ng relaxation); instance files use no-return.
Timings are wall-clock on whatever machine runs it; run it idle.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from record import header, write

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.io import read_instance
from tasking_opt.solvers import solve
from tasking_opt.solvers.paths.colgen import exact_blocks


def _days(files: list[str], synthetic: list[str]) -> list[tuple[str, Any, str]]:
    out = [(Path(f).name, read_instance(f), "no-return") for f in files]
    for spec in synthetic:
        seed = int(spec.rsplit("-s", 1)[1])
        inst = random_instance(60, horizon=1800.0, seed=seed,
                               reward="random")[0]
        out.append((spec, inst, "ng"))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instance", nargs="*", default=[])
    ap.add_argument("--synthetic", nargs="*", default=[])
    ap.add_argument("--limit", type=float, default=120.0)
    ap.add_argument("-o", "--output", default="bench_dual.json")
    a = ap.parse_args()
    rec = header("bench_dual")
    rec.update({"limit_s": a.limit, "rows": []})
    out = Path(a.output)
    for name, inst, relaxation in _days(a.instance, a.synthetic):
        blocks = int(exact_blocks(inst).max()) + 1
        row: dict[str, Any] = {"day": name, "collects": inst.num_collects,
                               "targets": inst.num_targets,
                               "blocks": blocks, "relaxation": relaxation}
        for dual in ("subgradient", "colgen"):
            res = solve(inst, solver="graph", relaxation=relaxation,
                        dual=dual, time_limit=a.limit, seed=0)
            row[dual] = {"plan": round(res.objective, 3),
                         "bound": round(res.bound, 4),
                         "runtime_s": round(res.runtime, 1),
                         "iterations": res.details.get("iterations"),
                         **({"dual": res.details["dual"]}
                            if "dual" in res.details else {})}
        rec["rows"].append(row)
        d = row["colgen"].get("dual", {})
        print(f"{name:28s} {inst.num_collects:7d} collects {blocks:4d} "
              f"blocks  subgradient {row['subgradient']['bound']:.4f}  "
              f"colgen {row['colgen']['bound']:.4f} (lp {d.get('lp')}, "
              f"converged {d.get('converged')}, "
              f"{row['colgen']['runtime_s']} s)", flush=True)
        write(out, rec)


if __name__ == "__main__":
    main()
