"""``tasking-opt info FILE``: sizes, horizon and probabilities, in a table."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from ..exceptions import TaskingError
from ..instance import EvaluationSet, Instance
from ..io import read
from ..onboard import Resources
from ..plan import Plan
from ._table import table


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "info",
        help="summarise an instance, evaluation set or plan file",
        description="Print sizes, horizon and a summary of the feasibility "
        "probabilities of an instance (or the size of an evaluation set or "
        "plan). A file that cannot be read gets one error line and the "
        "others are still shown; exit code 0 iff every file was read.",
    )
    p.add_argument("file", nargs="+", help="instance .npz, evaluation .npz "
                   "or plan .json")
    p.set_defaults(func=run)


def instance_rows(inst: Instance) -> list[tuple[str, object]]:
    c, w = inst.collects, inst.windows
    wd = w.end - w.start if len(w) else np.zeros(1)
    p = inst.p
    has_window = np.unique(w.target).size
    rows: list[tuple[str, object]] = [
        ("name", inst.name),
        ("epoch (UTC)", inst.meta.epoch),
        ("horizon", f"{inst.meta.horizon:,.0f} s "
                    f"({inst.meta.horizon / 3600:.1f} h)"),
        ("seed", inst.meta.seed),
        ("targets", inst.num_targets),
        ("targets with a window", has_window),
        ("windows", inst.num_windows),
        ("window duration mean / min / max",
         f"{wd.mean():.1f} / {wd.min():.1f} / {wd.max():.1f} s"),
        ("collects", inst.num_collects),
        ("collect duration", f"{float(np.median(c.duration)):.1f} s"
         if len(c) else "-"),
        ("slew rate / settle", _agility(inst)),
        ("transition entries", inst.transitions.num_entries),
        ("planning scenarios (K)", inst.num_scenarios),
    ]
    if len(c):
        q = np.quantile(p, [0.05, 0.5, 0.95])
        rows += [
            ("p(collect) mean", f"{p.mean():.3f}"),
            ("p(collect) 5/50/95 %", f"{q[0]:.2f} / {q[1]:.2f} / {q[2]:.2f}"),
            ("p = 1 / p = 0", f"{(p == 1).mean():.1%} / {(p == 0).mean():.1%}"),
        ]
    if inst.onboard is not None:
        rows += onboard_rows(inst)
    return rows


def onboard_rows(inst: Instance) -> list[tuple[str, object]]:
    """Stations, downlinks, eclipses and each satellite's resources."""
    ob = inst.onboard
    assert ob is not None
    d, e = ob.downlinks, ob.eclipses
    length = d.end - d.start if len(d) else np.zeros(1)
    names = inst.satellites.name  # type: ignore[union-attr]
    rows: list[tuple[str, object]] = [
        ("stations", ", ".join(ob.stations.name) or "-"),
        ("downlinks", f"{len(d):,} ({float(np.median(length)):.0f} s each)"
         if len(d) else 0),
        ("p(downlink) mean", f"{ob.feasible.mean():.3f}" if len(d) else "-"),
        ("eclipses", f"{len(e):,} ({(e.end - e.start).sum() / 3600:.1f} h "
                     "in shadow over the fleet)" if len(e) else 0),
    ]
    for s, res in enumerate(ob.resources):
        label = "resources" if len(names) == 1 else f"resources {names[s]}"
        rows.append((label, _resources(res)))
    return rows


def _resources(res: Resources) -> str:
    """A satellite's resource settings in the units people use."""
    parts = []
    if res.storage_capacity is not None:
        parts.append(f"storage {res.storage_capacity / 8e9:g} GB")
    per = (f"{res.collect_data / 1e9:g} Gbit per collect"
           if res.collect_data is not None else
           f"payload {res.payload_rate / 1e6:g} Mbit/s"
           if res.payload_rate is not None else None)
    if per:
        parts.append(per)
    if res.downlink_rate is not None:
        parts.append(f"downlink {res.downlink_rate / 1e6:g} Mbit/s")
    if res.battery_capacity is not None:
        parts.append(f"battery {res.battery_capacity / 3600:g} Wh, "
                     f"solar {res.solar_power:g} W")
    return "; ".join(parts) or "not modelled"


def file_rows(obj: Instance | EvaluationSet | Plan
              ) -> list[tuple[str, object]]:
    """The summary table of any tasking-opt file's content."""
    if isinstance(obj, Instance):
        return instance_rows(obj)
    if isinstance(obj, EvaluationSet):
        rows = [
            ("kind", "evaluation set"),
            ("name", obj.meta.name),
            ("instance", obj.instance_fingerprint[:16]),
            ("collects", obj.feasible.shape[0]),
            ("evaluation scenarios (M)", obj.num_scenarios),
            ("p(collect) mean", f"{obj.feasible.mean():.3f}"),
        ]
        dl = obj.downlink_feasible
        if dl is not None:
            rows += [("downlinks", dl.shape[0]),
                     ("p(downlink) mean",
                      f"{dl.mean():.3f}" if dl.size else "-")]
        return rows
    rows: list[tuple[str, object]] = [
        ("kind", "plan"),
        ("solver", obj.solver),
        ("collects", len(obj)),
    ]
    if obj.downlinks.size:
        rows.append(("downlinks", int(obj.downlinks.size)))
    return rows + [("instance", (obj.instance_fingerprint or "-")[:16])]


def run(args: argparse.Namespace) -> int:
    bad = 0
    shown = 0
    for path in args.file:
        try:
            obj = read(path)
        except TaskingError as exc:
            bad += 1
            print(f"error: {exc}", file=sys.stderr)
            continue
        if shown:
            print()
        shown += 1
        print(f"{path}")
        rows = file_rows(obj)
        print(table([(k, "-" if v is None else v) for k, v in rows]))
    return 1 if bad else 0


def _agility(inst: Instance) -> str:
    """Slew rate and settle time: of the satellite, or of each satellite
    of a fleet by name."""
    sats = inst.satellites
    assert sats is not None
    parts = [f"{m.rate:g} deg/s / {m.settle:g} s" for m in sats.slews()]
    if len(parts) == 1:
        return parts[0]
    return "; ".join(f"{n}: {p}" for n, p in zip(sats.name, parts,
                                                   strict=True))
