"""The CZML scene: satellites, targets and collects, deterministic."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tasking_opt.engine.synthetic import random_fleet_instance
from tasking_opt.exceptions import InvalidInstanceError
from tasking_opt.export import plan_czml, write_czml
from tasking_opt.export.schedule import utc
from tasking_opt.solvers import solve

from ..helpers import circular_ephemeris


@pytest.fixture(scope="module")
def fleet():
    inst, _ = random_fleet_instance(10, 2, horizon=2 * 3600.0, seed=2)
    inst = inst.replace(ephemeris=circular_ephemeris(2, 2 * 3600.0))
    return inst, solve(inst, solver="greedy").plan


def test_the_scene_holds_every_satellite_target_and_collect(fleet):
    inst, plan = fleet
    doc = json.loads(plan_czml(inst, plan))
    ids = [p["id"] for p in doc]
    assert ids[0] == "document" and doc[0]["version"] == "1.0"
    assert [f"satellite/{n}" for n in inst.satellites.name] == \
        [i for i in ids if i.startswith("satellite/")]
    assert sum(i.startswith("target/") for i in ids) == inst.num_targets
    collects = {p["id"]: p for p in doc if p["id"].startswith("collect/")}
    assert len(collects) == len(plan)
    k = int(plan.collects[0])
    pk = collects[f"collect/{k}"]
    c = inst.collects
    assert pk["availability"] == (f"{utc(inst.meta.epoch, c.start[k])}/"
                                  f"{utc(inst.meta.epoch, c.end[k])}")
    sat = inst.satellites.name[int(inst.collect_satellite[k])]
    assert pk["polyline"]["positions"]["references"][0] == \
        f"satellite/{sat}#position"
    rows = inst.ephemeris.samples(0)
    samples = doc[1]["position"]["cartesian"]
    assert len(samples) == 4 * (rows.stop - rows.start)
    assert samples[4:8] == [inst.ephemeris.t[1],
                            *inst.ephemeris.position[1].tolist()]


def test_same_plan_same_bytes(fleet, tmp_path: Path):
    inst, plan = fleet
    a = write_czml(inst, plan, tmp_path / "a.czml").read_bytes()
    b = write_czml(inst, plan, tmp_path / "b.czml").read_bytes()
    assert a == b


def test_an_instance_without_ephemeris_is_refused(fleet):
    inst, plan = fleet
    with pytest.raises(InvalidInstanceError, match="no nominal ephemeris"):
        plan_czml(inst.replace(ephemeris=None), plan)
