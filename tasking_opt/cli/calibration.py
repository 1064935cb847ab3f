"""``tasking-opt calibration INSTANCE.npz -o DIR``: does p(collect) predict
the held-out scenarios?

Writes ``DIR/calibration.csv`` (one row per p source and bin),
``DIR/calibration.md``, ``DIR/calibration.json`` (Brier scores and
decompositions, agreement of the p sources) and ``DIR/reliability.png``;
prints the Brier scores and the reliability table of each source.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
from pathlib import Path
from typing import Any

from ..exceptions import InvalidInstanceError
from ..instance import Instance
from ..io import atomic_write, read_evaluation, read_instance
from ..studies.calibration import (
    Calibration,
    brier_difference,
    calibration,
    compare_p,
    reliability_figure,
)
from ..studies.experiments import evaluation_path_for
from ._options import check_outputs
from ._table import table

__all__ = ["add_parser", "run"]

FILES = ("calibration.csv", "calibration.md", "calibration.json",
         "reliability.png")


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "calibration",
        help="reliability diagram and Brier score of p(collect) on the "
        "evaluation scenarios",
        description="Bin the collects by predicted p (the share of "
        "planning scenarios in which each is feasible) and compare each "
        "bin with the share of evaluation scenarios in which its collects "
        "are feasible; print the Brier score with its reliability / "
        "resolution / uncertainty decomposition. --compare scores the p of "
        "other instances of the same collects (e.g. a linearised ensemble, "
        "or more planning scenarios) on the same evaluation set.",
    )
    p.add_argument("instance", type=Path, help="instance .npz")
    p.add_argument("--evaluation", "-e", type=Path,
                   help="evaluation set (default: X.eval.npz beside X.npz)")
    p.add_argument("--compare", type=Path, nargs="+", default=[],
                   metavar="OTHER", help="instances of the same collects "
                   "whose p to score as well")
    p.add_argument("--bins", type=_positive_int, default=10, metavar="B",
                   help="bin width 1/B, bins centred on 0, 1/B, ..., 1 "
                   "(default 10)")
    p.add_argument("-o", "--output", type=Path, required=True,
                   metavar="DIR", help="output folder (created)")
    p.set_defaults(func=run)


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got "
                                         f"{text!r}")
    return value


def _label(path: Path, inst: Instance) -> str:
    ens = inst.meta.scenario.get("ensemble", "")
    return (f"{path.name.removesuffix('.npz')} (K={inst.num_scenarios}"
            f"{', ' + ens if ens else ''})")


def _csv(results: list[Calibration]) -> str:
    buf = io.StringIO()
    rows = [{"source": c.name, "planning_scenarios": c.num_planning, **r}
            for c in results for r in c.reliability.rows()]
    w = csv.DictWriter(buf, fieldnames=list(rows[0]) if rows else ["source"])
    w.writeheader()
    w.writerows(rows)
    return buf.getvalue()


def _brier_rows(results: list[Calibration]) -> list[tuple[Any, ...]]:
    return [(c.name, c.num_collects, c.num_evaluation, c.brier.score,
             c.brier.reliability, c.brier.resolution, c.brier.uncertainty)
            for c in results]


BRIER_HEAD = ["p source", "collects", "M", "Brier", "reliability",
              "resolution", "uncertainty"]
BIN_HEAD = ["bin", "collects", "mean p", "observed", "95% (scenarios)",
            "95% (Wilson)"]


def _bin_rows(c: Calibration) -> list[tuple[Any, ...]]:
    return [(f"{r['bin_low']:.3f}-{r['bin_high']:.3f}", r["collects"],
             f"{r['mean_p']:.4f}", f"{r['observed']:.4f}",
             f"{r['scenario_low']:.3f}-{r['scenario_high']:.3f}",
             f"{r['wilson_low']:.4f}-{r['wilson_high']:.4f}")
            for r in c.reliability.rows()]


def _markdown(rows: list[tuple[Any, ...]], head: list[str]) -> str:
    def cell(v: Any) -> str:
        return f"{v:.5f}" if isinstance(v, float) else str(v)

    out = ["| " + " | ".join(head) + " |",
           "|" + "|".join("---" for _ in head) + "|"]
    out += ["| " + " | ".join(cell(v) for v in r) + " |" for r in rows]
    return "\n".join(out)


def run(args: argparse.Namespace) -> int:
    ev_path = args.evaluation or evaluation_path_for(args.instance)
    if ev_path is None:
        raise InvalidInstanceError(
            "evaluation", "no evaluation set beside the instance; give "
            "--evaluation FILE", str(args.instance))
    out: Path = args.output
    check_outputs([out / f for f in FILES], folders=[out],
                  inputs=[args.instance, ev_path, *args.compare])
    inst = read_instance(args.instance)
    ev = read_evaluation(ev_path)
    try:
        ev.check_matches(inst)
    except InvalidInstanceError as exc:
        raise exc.with_file(exc.file or str(ev_path)) from None
    results = [calibration(inst, ev, bins=args.bins,
                           name=_label(args.instance, inst))]
    agreement: list[dict[str, Any]] = []
    for path in args.compare:
        other = read_instance(path)
        if other.fingerprint != inst.fingerprint:
            raise InvalidInstanceError(
                "instance_fingerprint", "not the same collects as "
                f"{args.instance}", str(path))
        results.append(calibration(inst, ev, bins=args.bins, p=other.p,
                                   name=_label(path, other)))
        row: dict[str, Any] = {"a": results[0].name, "b": results[-1].name,
                               **compare_p(inst.p, other.p)}
        row["brier_difference"] = brier_difference(inst.p, other.p,
                                                   ev.feasible)
        k = min(inst.num_scenarios, other.num_scenarios)
        if other.meta.seed == inst.meta.seed:
            # same seed: the first k planning scenarios start from the same
            # sampled errors, so their cells compare draw by draw
            row["shared_columns"] = k
            row["cells_equal"] = float(
                (inst.feasible[:, :k] == other.feasible[:, :k]).mean())
        agreement.append(row)
    out.mkdir(parents=True, exist_ok=True)
    reliability_figure({c.name: c.reliability for c in results},
                       out / "reliability.png",
                       title=f"Reliability of p(collect): {inst.name}, "
                       f"{ev.num_scenarios} evaluation scenarios")
    with atomic_write(out / "calibration.csv", "w") as fh:
        fh.write(_csv(results))
    md = ["# Calibration of p(collect)", "",
          f"Instance `{args.instance}`, evaluation set `{ev_path}` "
          f"({ev.num_scenarios} scenarios).", "",
          _markdown(_brier_rows(results), BRIER_HEAD)]
    for c in results:
        md += ["", f"## {c.name}", "", _markdown(_bin_rows(c), BIN_HEAD)]
    with atomic_write(out / "calibration.md", "w") as fh:
        fh.write("\n".join(md) + "\n")
    info = {"instance": str(args.instance), "evaluation": str(ev_path),
            "bins": args.bins,
            "sources": [{"name": c.name, "planning_scenarios": c.num_planning,
                         "brier": c.brier.as_dict(),
                         "bins": c.reliability.rows()} for c in results],
            "agreement": agreement}
    with atomic_write(out / "calibration.json", "w") as fh:
        json.dump(info, fh, indent=1)
    print(table([r[:3] + tuple(f"{v:.5f}" for v in r[3:])
                 for r in _brier_rows(results)], BRIER_HEAD))
    for c in results:
        print(f"\n{c.name}")
        print(table(_bin_rows(c), BIN_HEAD))
    for a in agreement:
        extra = (f", cells equal on the first {a['shared_columns']} "
                 f"columns {a['cells_equal']:.6f}"
                 if "cells_equal" in a else "")
        bd = a["brier_difference"]
        print(f"\np agreement, {a['b']} vs {a['a']}: mean |diff| "
              f"{a['mean_abs_diff']:.5f}, max {a['max_abs_diff']:.3f}, "
              f"differ {100 * a['share_different']:.2f} % of collects"
              f"{extra}; Brier difference {bd['difference']:+.5f} "
              f"(95 % over scenarios {bd['low']:+.5f} .. {bd['high']:+.5f})")
    print(f"wrote {', '.join(str(out / f) for f in FILES)}")
    return 0
