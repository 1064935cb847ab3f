"""The operator's schedule: one row per planned collect, in satellite and
time order, UTC times, off-nadir angles from the ephemeris."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from tasking_opt.engine.synthetic import random_fleet_instance
from tasking_opt.ephemeris import ecef_of, off_nadir
from tasking_opt.export import SCHEDULE_COLUMNS, schedule_rows, write_schedule
from tasking_opt.export.schedule import utc
from tasking_opt.plan import Plan

from ..helpers import circular_ephemeris, circular_position


@pytest.fixture(scope="module")
def fleet():
    inst, _ = random_fleet_instance(12, 2, horizon=3 * 3600.0, seed=1)
    inst = inst.replace(ephemeris=circular_ephemeris(2, 3 * 3600.0))
    # the first collects of a few targets on each satellite
    seqs = {}
    for s, name in enumerate(inst.satellites.name):
        lo, hi = inst.satellite_collect_ptr[s:s + 2]
        idx = np.arange(lo, hi)
        first = idx[np.unique(inst.collects.target[idx],
                              return_index=True)[1]]
        mine = first[inst.collects.target[first] % 2 == s][:3]
        seqs[name] = mine[np.argsort(inst.collects.start[mine])]
    return inst, Plan.from_sequences(seqs)


def test_one_row_per_collect_by_satellite_then_time(fleet):
    inst, plan = fleet
    rows = schedule_rows(inst, plan)
    assert [r["collect"] for r in rows] != []
    assert sorted(r["collect"] for r in rows) == sorted(plan.collects.tolist())
    names = inst.satellites.name
    keys = [(names.index(r["satellite"]), r["start_utc"]) for r in rows]
    assert keys == sorted(keys)
    assert {r["satellite"] for r in rows} == set(names)
    for r in rows:
        k = r["collect"]
        assert r["satellite"] == names[int(inst.collect_satellite[k])]
        assert r["target"] == inst.targets.id[int(inst.collects.target[k])]
        assert r["start_utc"] == utc(inst.meta.epoch, inst.collects.start[k])


def test_off_nadir_comes_from_the_satellite_position(fleet):
    inst, plan = fleet
    c, tg = inst.collects, inst.targets
    for r in schedule_rows(inst, plan)[:5]:
        k = r["collect"]
        s = int(inst.collect_satellite[k])
        sat = circular_position(s, c.start[k], inst.num_satellites)
        tr = ecef_of(tg.lat[c.target[k]], tg.lon[c.target[k]],
                     tg.alt[c.target[k]])
        assert r["off_nadir_start_deg"] == pytest.approx(
            float(off_nadir(sat, tr)), abs=1e-3)


def test_no_ephemeris_leaves_the_angles_empty(fleet):
    inst, plan = fleet
    rows = schedule_rows(inst.replace(ephemeris=None), plan)
    assert rows and all(r["off_nadir_start_deg"] == "" for r in rows)


def test_utc_times():
    assert utc("2024-06-01T00:00:00Z", 86399.9996) == \
        "2024-06-01T23:59:59.999Z"
    assert utc("2024-12-31T23:00:00Z", 7200.0) == "2025-01-01T01:00:00.000Z"


def test_the_csv_holds_the_rows(fleet, tmp_path: Path):
    inst, plan = fleet
    path = write_schedule(inst, plan, tmp_path / "s.csv")
    with path.open() as f:
        got = list(csv.DictReader(f))
    assert tuple(got[0]) == SCHEDULE_COLUMNS
    want = schedule_rows(inst, plan)
    assert len(got) == len(want)
    assert [int(r["collect"]) for r in got] == [r["collect"] for r in want]
    assert np.isclose(float(got[0]["los_start_x"]), want[0]["los_start_x"])
    assert [p.name for p in tmp_path.iterdir()] == ["s.csv"]
