"""The milp solver plans onboard resources exactly: downlinks, storage and
battery rows (tasking_opt.solvers.milp.formulations.resources).

A brute force enumerates every set of collects and downlinks of a tiny
day, keeps those the onboard rules (issue 28's specification, written out
below by hand) allow and takes the best expected reward; the MILP's
optimum must equal it, its plan keep the rules and its bound lie above.
"""

from __future__ import annotations

import math
from itertools import pairwise

import numpy as np
import pytest

from tasking_opt.engine.synthetic import random_instance
from tasking_opt.evaluate import is_feasible
from tasking_opt.onboard import (
    Downlinks,
    Eclipses,
    Onboard,
    Resources,
    Stations,
)
from tasking_opt.plan import Plan
from tasking_opt.solvers import solve
from tasking_opt.solvers.base import collect_weights
from tasking_opt.solvers.milp.formulations.build import build
from tasking_opt.solvers.milp.formulations.resources import plan_fits

TOL = 1e-9


# -- tiny onboard days -------------------------------------------------------

def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def onboard_day(resources, *, seed=0, targets=4, satellites=1,
                contacts=((150.0, 3), (420.0, 2)), slot=15.0,
                eclipses=(), feasible_share=0.8, horizon=600.0):
    """random_instance(targets) on a short day (windows of 5-15 s, so one
    or two collects each) with a hand-made Onboard: per satellite, one
    contact per ``(start, slots)`` entry holding ``slots`` adjacent slots
    of ``slot`` s, each pointing some tens of degrees off its neighbouring
    collects (slews with them take seconds), and ``eclipses`` per
    satellite as ``(start, end)`` pairs."""
    inst, _ = random_instance(targets, horizon=horizon, seed=seed,
                              window_duration=(5.0, 15.0),
                              satellites=satellites)
    rng = np.random.default_rng(seed + 100)
    c = inst.collects
    sat, st, en, l0, l1 = [], [], [], [], []
    for s in range(satellites):
        mine = np.flatnonzero(inst.collect_satellite == s)
        for t0, n in contacts:
            t0 = t0 + 37.0 * s
            base = c.los_start[mine[np.argmin(np.abs(c.start[mine] - t0))]]
            for i in range(n):
                a = t0 + i * slot
                v0 = _unit(base + rng.normal(0.0, 0.3, 3))
                sat.append(s)
                st.append(a)
                en.append(a + slot)
                l0.append(v0)
                l1.append(_unit(v0 + rng.normal(0.0, 0.02, 3)))
    d = Downlinks(np.array(sat, np.int32), np.zeros(len(sat), np.int32),
                  np.array(st), np.array(en), np.reshape(l0, (-1, 3)),
                  np.reshape(l1, (-1, 3)))
    feas = rng.random((len(d), inst.num_scenarios)) < feasible_share
    es, e0, e1 = [], [], []
    for s in range(satellites):
        for a, b in eclipses:
            es.append(s)
            e0.append(a)
            e1.append(b)
    ecl = (Eclipses(np.array(es, np.int32), np.array(e0), np.array(e1))
           if es else Eclipses.empty())
    res = tuple(resources for _ in range(satellites)) \
        if isinstance(resources, Resources) else tuple(resources)
    ob = Onboard(res, Stations(("north",), [70.0], [20.0], [0.0], [5.0]),
                 d, feas, ecl)
    return inst.replace(onboard=ob)


# -- the rules, written out from the specification ----------------------------

def _timeline(inst, collects, downlinks, s):
    """Activities of satellite ``s`` by start (a collect first on a tie):
    (kind, start, end, los_start, los_end), kind "c" or "d"."""
    c, d = inst.collects, inst.onboard.downlinks
    acts = [("c", c.start[i], c.end[i], c.los_start[i], c.los_end[i])
            for i in collects if inst.collect_satellite[i] == s]
    acts += [("d", d.start[j], d.end[j], d.los_start[j], d.los_end[j])
             for j in downlinks if d.satellite[j] == s]
    return sorted(acts, key=lambda a: (a[1], a[0] == "d"))


def _slew(inst, s, a, b):
    return float(inst.satellites.slew(s).slew_time(a[4], b[3]))


def rules_allow(inst, collects, downlinks):
    """Rules 2, 3 and 5 (collect-to-collect pairs: the transitions)."""
    horizon = inst.meta.horizon
    for s, res in enumerate(inst.onboard.resources):
        tl = _timeline(inst, collects, downlinks, s)
        slews = [_slew(inst, s, a, b) for a, b in pairwise(tl)]
        for (a, b), sl in zip(pairwise(tl), slews, strict=True):
            if "d" in (a[0], b[0]) and a[2] + sl > b[1]:
                return False
        # rule 3: data at a collect's start, min(stored, volume) leaves at
        # a downlink's end; nominal level <= capacity
        if res.models_data and res.storage_capacity is not None:
            ev = sorted(((a[1] if a[0] == "c" else a[2]), i)
                        for i, a in enumerate(tl))
            level = res.initial_storage
            for _, i in ev:
                a = tl[i]
                if a[0] == "c":
                    level += res.data_per_collect(a[2] - a[1])
                else:
                    level -= min(level, res.downlink_rate * (a[2] - a[1]))
                if level > res.storage_capacity * (1 + TOL) + TOL:
                    return False
        # rule 5: charge over piecewise constant power, capped
        if res.models_power:
            e = inst.onboard.eclipses
            shade = [(a, b) for k, (a, b) in enumerate(zip(e.start, e.end, strict=True))
                     if e.satellite[k] == s]
            # the slew into each activity runs just before it starts
            slew_start = [b[1] - sl for b, sl in zip(tl[1:], slews,
                                                     strict=True)]
            cuts = {0.0, horizon, *slew_start}
            for a in tl:
                cuts |= {a[1], a[2]}
            for a, b in shade:
                cuts |= {a, b}
            t = sorted(x for x in cuts if 0.0 <= x <= horizon)
            q = res.battery_capacity if res.initial_charge is None \
                else res.initial_charge
            for t0, t1 in pairwise(t):
                mid = 0.5 * (t0 + t1)
                load = res.idle_power
                for i, a in enumerate(tl):
                    if a[1] <= mid < a[2]:
                        load = res.imaging_power if a[0] == "c" \
                            else res.downlink_power
                    elif i < len(slews) and slew_start[i] <= mid < \
                            tl[i + 1][1]:
                        load = res.slewing_power
                sun = not any(a <= mid < b for a, b in shade)
                q = min(res.battery_capacity,
                        q + ((res.solar_power if sun else 0.0) - load)
                        * (t1 - t0))
                if q < res.minimum_charge - TOL * max(1.0,
                                                      res.minimum_charge):
                    return False
    return True


def brute_force(inst, resources=True, cross_check=False):
    """Best expected reward over every plan the rules allow (with
    ``resources`` False: the collects' rules only), and one such plan.
    With ``cross_check`` every plan's verdict is also the shared scorer's
    (``is_feasible``)."""
    c = inst.collects
    w = collect_weights(inst, "expected")
    d = inst.onboard.downlinks
    acts = [("c", int(i)) for i in range(inst.num_collects)]
    if resources:
        acts += [("d", int(j)) for j in range(len(d))]
    acts.sort(key=lambda a: (c.start[a[1]] if a[0] == "c"
                             else d.start[a[1]], a[0] == "d"))
    best = [-1.0, None]

    def visit(k, cs, ds, used):
        # every collect pair in time order on one satellite must follow
        val = float(w[cs].sum())
        if cross_check:
            ok = rules_allow(inst, cs, ds)
            assert ok == is_feasible(Plan(cs, downlinks=sorted(ds)),
                                     inst).ok, (cs, ds)
        if val > best[0] + 1e-12 and (not resources or rules_allow(
                inst, cs, ds)):
            best[:] = [val, (list(cs), list(ds))]
        for m in range(k, len(acts)):
            kind, i = acts[m]
            if kind == "c":
                if c.target[i] in used:
                    continue
                s = inst.collect_satellite[i]
                prev = [a for a in cs if inst.collect_satellite[a] == s]
                if prev and not inst.transitions.may_follow(
                        np.array([prev[-1]]), np.array([i]))[0]:
                    continue
                visit(m + 1, [*cs, i], ds, used | {int(c.target[i])})
            else:
                visit(m + 1, cs, [*ds, i], used)

    visit(0, [], [], frozenset())
    return best[0], best[1]


def _value(inst, plan):
    return float(collect_weights(inst, "expected")[plan.collects].sum())


def _check(inst, r, best):
    assert rules_allow(inst, list(r.plan.collects), list(r.plan.downlinks))
    assert plan_fits(inst, r.plan)
    assert is_feasible(r.plan, inst).ok
    assert _value(inst, r.plan) == pytest.approx(best, abs=1e-7)
    assert r.bound is not None and r.bound >= best - 1e-7


# -- the tests ---------------------------------------------------------------

STORAGE = Resources(storage_capacity=2.0, collect_data=1.0,
                    downlink_rate=1.0 / 15.0)  # a slot moves one collect
BATTERY = Resources(battery_capacity=100.0, initial_charge=40.0,
                    minimum_charge=10.0, imaging_power=4.0,
                    solar_power=0.02, idle_power=0.01, slewing_power=0.01,
                    downlink_power=0.5)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_storage_tight_day_meets_the_brute_force(seed):
    inst = onboard_day(STORAGE, seed=seed, targets=5)
    free, _ = brute_force(inst, resources=False)
    best, _ = brute_force(inst, cross_check=seed == 0)
    r = solve(inst, solver="milp", seed=0)
    _check(inst, r, best)
    assert r.status.value == "optimal"
    if seed == 0:
        # the storage decides: without it more reward fits
        assert free > best + 1e-6
        assert r.plan.downlinks.size >= 1


def test_no_downlinks_leave_room_for_the_capacity_only():
    inst = onboard_day(STORAGE, seed=0, targets=5, contacts=())
    best, _ = brute_force(inst)
    r = solve(inst, solver="milp", seed=0)
    _check(inst, r, best)
    assert len(r.plan) == 2 and r.plan.downlinks.size == 0


@pytest.mark.parametrize("seed", [0, 3])
def test_battery_tight_day_meets_the_brute_force(seed):
    inst = onboard_day(BATTERY, seed=seed, targets=5,
                       eclipses=((100.0, 400.0),))
    free, _ = brute_force(inst, resources=False)
    best, _ = brute_force(inst, cross_check=seed == 0)
    assert free > best + 1e-6  # the battery decides
    r = solve(inst, solver="milp", seed=0)
    _check(inst, r, best)
    assert r.status.value == "optimal"


def test_storage_and_battery_together():
    both = Resources(storage_capacity=2.0, collect_data=1.0,
                     downlink_rate=1.0 / 15.0, battery_capacity=30.0,
                     initial_charge=25.0, minimum_charge=10.0,
                     imaging_power=2.0, downlink_power=0.3,
                     solar_power=0.05, idle_power=0.02,
                     slewing_power=0.02)
    inst = onboard_day(both, seed=4, targets=5, eclipses=((0.0, 200.0),
                                                          (350.0, 500.0)))
    best, _ = brute_force(inst, cross_check=True)
    r = solve(inst, solver="milp", seed=0)
    _check(inst, r, best)


def test_a_fleet_plans_each_satellite_on_its_own_rows():
    tight = Resources(storage_capacity=1.0, collect_data=1.0,
                      downlink_rate=1.0 / 15.0)
    power = Resources(battery_capacity=50.0, initial_charge=20.0,
                      downlink_rate=1.0,
                      minimum_charge=10.0, imaging_power=2.0,
                      idle_power=0.01, slewing_power=0.01)
    inst = onboard_day((tight, power), seed=5, targets=5, satellites=2,
                       contacts=((200.0, 2),))
    best, _ = brute_force(inst)
    r = solve(inst, solver="milp", seed=0)
    _check(inst, r, best)
    assert r.status.value == "optimal"
    assert set(inst.onboard.downlinks.satellite[r.plan.downlinks]) <= {0}


SLEWY = Resources(battery_capacity=60.0, initial_charge=30.0,
                  minimum_charge=10.0, imaging_power=2.0,
                  slewing_power=1.0, idle_power=0.01)


@pytest.mark.parametrize("seed", [6, 8, 11])
def test_costly_slews_give_a_flyable_plan_and_a_valid_bound(seed):
    # slewing above idle: the model charges each slew conservatively, so
    # its plan keeps the rules and is worth at most the optimum (on these
    # days exactly the optimum), and the bound is the relaxed model's
    inst = onboard_day(SLEWY, seed=seed, targets=5,
                       eclipses=((0.0, 600.0),))
    best, (cs, ds) = brute_force(inst, cross_check=seed == 6)
    r = solve(inst, solver="milp", seed=0)
    assert rules_allow(inst, list(r.plan.collects), list(r.plan.downlinks))
    assert is_feasible(r.plan, inst).ok
    assert _value(inst, r.plan) == pytest.approx(best, abs=1e-7)
    assert r.bound is not None and r.bound >= best - 1e-7
    assert r.details["resources"]["slewing_load"] == "conservative"
    assert r.details["bound_source"] == "highs (relaxed model)"
    b = build(inst, "clique", "expected", onboard=True)
    assert not b.resources.exact
    # the optimum's own vector fits the conservative rows
    v = b.warm_start(Plan(cs, downlinks=ds))
    act = b.model.matrix() @ v
    assert (act <= b.model.row_upper + 1e-7).all()
    assert (act >= b.model.row_lower - 1e-7).all()
    assert (v >= b.model.col_lower - 1e-9).all()


def test_a_relaxed_optimum_that_keeps_the_rules_is_proven():
    # slews cost little more than idling: the relaxed model's plan keeps
    # the true rules, so it is optimal with the relaxed model's bound
    mild = Resources(battery_capacity=60.0, initial_charge=30.0,
                     minimum_charge=10.0, imaging_power=2.0,
                     slewing_power=0.02, idle_power=0.01)
    inst = onboard_day(mild, seed=6, targets=5, eclipses=((0.0, 600.0),))
    best, _ = brute_force(inst)
    r = solve(inst, solver="milp", seed=0)
    _check(inst, r, best)
    assert r.status.value == "optimal"
    assert r.details["relaxed"]["plan_keeps_the_rules"]


@pytest.mark.parametrize("formulation", ["pairwise", "flow"])
def test_every_formulation_takes_the_rows(formulation):
    inst = onboard_day(STORAGE, seed=0, targets=5)
    best, _ = brute_force(inst)
    r = solve(inst, solver="milp", seed=0, formulation=formulation)
    _check(inst, r, best)


def test_the_warm_start_vector_is_feasible_in_the_model():
    inst = onboard_day(BATTERY, seed=0, targets=5,
                       eclipses=((100.0, 400.0),))
    cold = solve(inst, solver="milp", seed=0, warm_start=False)
    best, (cs, ds) = brute_force(inst)
    _check(inst, cold, best)
    b = build(inst, "clique", "expected", onboard=True)
    v = b.warm_start(Plan(cs, downlinks=ds))
    a = b.model.matrix()
    act = a @ v
    assert (act <= b.model.row_upper + 1e-7).all()
    assert (act >= b.model.row_lower - 1e-7).all()
    assert (v <= b.model.col_upper + 1e-9).all()
    assert (v >= b.model.col_lower - 1e-9).all()


def test_the_cvxpy_front_end_reads_the_same_rows():
    pytest.importorskip("cvxpy")
    inst = onboard_day(STORAGE, seed=0, targets=5)
    best, _ = brute_force(inst)
    r = solve(inst, solver="milp-cvxpy", seed=0)
    _check(inst, r, best)
    assert r.plan.downlinks.size >= 1


@pytest.mark.parametrize("solver,opts,word", [
    ("milp", {"method": "lns"}, "method 'lns'"),
    ("milp", {"method": "lagrangian-fixing"}, "method 'lagrangian-fixing'"),
    ("milp-fixing", {}, "method 'lagrangian-fixing'"),
    ("milp", {"frontend": "cpsat"}, "CP-SAT"),
    ("milp", {"engine": "cpsat"}, "CP-SAT"),
    ("cpsat", {}, "CP-SAT"),
    ("milp", {"objective": "cvar"}, "risk"),
])
def test_options_without_resource_rows_fly_their_plan(solver, opts, word):
    """Where the MILP cannot hold the resource rows, it plans the collects
    and make_result flies the plan: feasible, with the reason in the
    details, its bound still one of the resource problem."""
    inst = onboard_day(STORAGE, seed=0, targets=3)
    best, _ = brute_force(inst)
    r = solve(inst, solver=solver, seed=0, **opts)
    assert is_feasible(r.plan, inst)
    assert word in r.details["resources"]
    assert "collects_dropped" in r.details["downlinks"]
    if r.details["downlinks"]["collects_dropped"]:
        # no proof of the collects' model survives the repair
        assert r.status.value == "feasible"
        assert r.termination.value not in ("optimal", "gap")
    if r.objective_kind == "expected":  # best is the expected reward's
        assert r.objective <= best + 1e-7
        if r.bound is not None:
            assert r.bound >= best - 1e-7


def test_without_onboard_the_model_has_no_resource_rows():
    inst, _ = random_instance(5, horizon=600.0, seed=0,
                              window_duration=(5.0, 15.0))
    plain = build(inst, "clique", "expected")
    asked = build(inst, "clique", "expected", onboard=True)
    assert asked.resources is None
    assert plain.model.num_rows == asked.model.num_rows
    assert plain.model.num_cols == asked.model.num_cols
    assert math.isclose(solve(inst, solver="milp", seed=0).objective,
                        brute_force(inst.replace(onboard=Onboard(
                            (Resources(),), Stations((), [], [], [], []),
                            Downlinks.empty(), np.zeros((0, 10), bool),
                            Eclipses.empty())), resources=False)[0],
                        abs_tol=1e-7)


def test_auto_flies_the_plan_of_a_day_too_dense_for_the_resource_rows(
        monkeypatch):
    """Above the activity cap, method auto takes the plan of the
    resource search and the throughput bound (the slewing windows grow
    with the square of the density); method direct still builds the
    resource rows."""
    from tasking_opt.solvers.milp.methods import onboard

    inst = onboard_day(STORAGE, seed=0, targets=3)
    best, _ = brute_force(inst)
    monkeypatch.setattr(onboard, "AUTO_ONBOARD_MAX_ACTIVITIES", 2)
    r = solve(inst, solver="milp", seed=0, time_limit=30)
    assert "activities on one satellite" in r.details["resources"]
    assert r.details["plan_source"].startswith("resource search")
    assert is_feasible(r.plan, inst).ok
    assert r.objective <= best + 1e-7
    assert r.bound is not None and r.bound >= best - 1e-7
    d = solve(inst, solver="milp", method="direct", seed=0)
    assert isinstance(d.details["resources"], dict)  # its rows
    assert d.objective == pytest.approx(best)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_throughput_bound_holds_and_sees_the_storage(seed):
    from tasking_opt.solvers.base import trivial_bound
    from tasking_opt.solvers.milp.methods.onboard import (
        searched_plan,
        throughput_bound,
    )
    from tasking_opt.solvers.milp.options import MilpOptions

    inst = onboard_day(STORAGE, seed=seed, targets=5)
    best, _ = brute_force(inst)
    bound, info = throughput_bound(inst, MilpOptions(), 30.0)
    assert info["termination"] == "optimal"
    assert bound >= best - 1e-7
    if seed == 0:
        # the storage decides (it holds two collects, a slot moves one):
        # far below every target at its best collect
        assert bound < trivial_bound(inst, "expected") - 0.5
    plan = searched_plan(inst, 10.0)
    assert is_feasible(plan, inst).ok and _value(inst, plan) <= best + 1e-7
