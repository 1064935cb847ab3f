"""A study run's rows against the committed study's, row by row.

Reads two ``results.csv`` files written by ``tasking-opt reproduce paper``
(the committed one, ``results/paper/results.csv``, and a new run's) and
prints, for each row of the new run, the termination, planning objective,
bound and realised mean / CVaR 10 % of both, flagging rows whose proof is
lost, whose proven plan changed, or whose planning objective is lower.

Usage::

    tasking-opt reproduce paper -o runs/paper2 --time-limit 60 --workers 1
    python benchmarks/bench_study_rows.py runs/paper2/results.csv \\
        -o benchmarks/results/bench_study_rows.json

Time-limited rows move with the machine's load and speed (a minute-long
run of the 1200-target 5000 m day ends anywhere in 991.7-998.3 on this
machine), so a lower objective on such a row is a flag to look at, not by
itself a regression.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

from record import header, write


def _num(x: str) -> float:
    try:
        return float(x)
    except ValueError:
        return math.nan


def compare(old_csv: Path, new_csv: Path) -> list[dict[str, object]]:
    """One record per row of ``new_csv`` with its committed twin."""
    with open(old_csv, newline="") as fh:
        old = {(r["instance"], r["label"]): r for r in csv.DictReader(fh)}
    with open(new_csv, newline="") as fh:
        new = list(csv.DictReader(fh))
    out = []
    for r in new:
        o = old.get((r["instance"], r["label"]))
        if o is None:
            continue
        flags = []
        if o["termination"] == "optimal" and r["termination"] != "optimal":
            flags.append("proof lost")
        if (o["termination"] == "optimal" == r["termination"]
                and _num(o["objective"]) != _num(r["objective"])):
            flags.append("other optimum")
        if _num(r["objective"]) < _num(o["objective"]) - 1e-6:
            flags.append("lower objective")
        row: dict[str, object] = {"instance": r["instance"],
                                  "row": r["label"], "flags": flags}
        for key in ("termination", "objective", "bound", "realised_mean",
                    "realised_cvar", "runtime"):
            a, b = o.get(key, ""), r.get(key, "")
            if key == "termination":
                row[key] = [a, b]
            else:
                row[key] = [None if math.isnan(_num(a)) else _num(a),
                            None if math.isnan(_num(b)) else _num(b)]
        out.append(row)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("new", type=Path, help="the new run's results.csv")
    ap.add_argument("--committed", type=Path,
                    default=Path("results/paper/results.csv"))
    ap.add_argument("-o", "--output", type=Path)
    args = ap.parse_args(argv)
    record = header("bench_study_rows.py: a study run against the "
                    "committed study, row by row")
    rows = compare(args.committed, args.new)

    def fmt(v: object) -> str:
        return "-" if v is None else f"{v:.2f}"

    for r in rows:
        ob, nb = r["objective"]  # type: ignore[misc]
        om, nm = r["realised_mean"]  # type: ignore[misc]
        print(f"{str(r['instance'])[:26]:<26} {str(r['row'])[:36]:<36} "
              f"{fmt(ob):>8} -> {fmt(nb):>8}  realised {fmt(om):>8} -> "
              f"{fmt(nm):>8}  {', '.join(r['flags'])}")  # type: ignore[arg-type]
    flagged = [r for r in rows if r["flags"]]
    print(f"{len(rows)} rows, {len(flagged)} flagged")
    if args.output is not None:
        record.update({"committed": str(args.committed),
                       "new": str(args.new), "rows": rows})
        write(args.output, record)
    return 0


if __name__ == "__main__":
    sys.exit(main())
