"""Downlinks and resource limits for any plan of collects.

:func:`schedule_downlinks` walks each satellite's planned collects in time
order beside its downlink slots and builds the plan an operator would fly:
a downlink is taken when it follows the last activity under the slew
rule, data is aboard above a threshold and the battery allows it, and it
gives way to the planned collects it would block unless the storage is
too full to hold them; a collect is dropped when it would overfill the
storage or drain the battery below its minimum. It is the greedy's downlink rule ("downlink
when in contact and storage is above a threshold"), and it makes the plan
of a solver that plans collects only feasible on a day with onboard
resources (docs/resources.md).

The storage and battery it tracks follow the scorer's rules
(:mod:`tasking_opt.onboard`): a collect's data is stored at its start, a
downlink's leaves at its end; the battery charges with the solar power
outside eclipses, capped at its capacity, and carries the imaging,
downlink, slewing (for each slew's time, just before the activity it
turns to) and idle loads.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from ..instance import Instance
from ..onboard import Resources
from ..plan import Plan

__all__ = ["Battery", "schedule_downlinks"]

class Battery:
    """A satellite's charge, advanced interval by interval.

    Parameters
    ----------
    res
        The satellite's resources (``battery_capacity`` set).
    shadow_start, shadow_end
        The satellite's eclipse intervals, sorted and disjoint.

    Examples
    --------
    >>> b = Battery(Resources(battery_capacity=100.0, initial_charge=50.0,
    ...                       solar_power=2.0, idle_power=1.0),
    ...             np.array([10.0]), np.array([20.0]))
    >>> b.advance(50.0, 0.0, 30.0, 1.0)   # +10, -10 in shadow, +10
    (60.0, 50.0)
    """

    def __init__(self, res: Resources, shadow_start: NDArray,
                 shadow_end: NDArray) -> None:
        assert res.battery_capacity is not None
        self.capacity = float(res.battery_capacity)
        self.minimum = float(res.minimum_charge)
        self.solar = float(res.solar_power)
        self.start = np.asarray(shadow_start, dtype=np.float64)
        self.end = np.asarray(shadow_end, dtype=np.float64)

    def advance(self, charge: float, t0: float, t1: float, load: float
                ) -> tuple[float, float]:
        """Charge at ``t1`` and the lowest charge over ``[t0, t1]``, from
        ``charge`` at ``t0`` under a constant ``load`` (W)."""
        if t1 <= t0:
            return charge, charge
        lo = charge
        # the eclipse edges inside [t0, t1] split it into pieces of one power
        i = int(np.searchsorted(self.end, t0, side="right"))
        t = t0
        while t < t1:
            if i < self.start.size and self.start[i] <= t:
                nxt, sunlit = min(float(self.end[i]), t1), False
                i += 1
            else:
                nxt = t1 if i >= self.start.size else min(
                    float(self.start[i]), t1)
                sunlit = True
            power = (self.solar if sunlit else 0.0) - load
            charge = min(self.capacity, charge + power * (nxt - t))
            lo = min(lo, charge)
            t = nxt
        return charge, lo

    def follow(self, res: Resources, charge: float, t_end: float | None,
               slew_s: float, start: float, end: float, load: float,
               horizon: float) -> float | None:
        """Charge at ``end`` after an activity over ``[start, end]`` with
        ``load`` W, from ``charge`` at ``t_end`` (the previous activity's
        end; None: no activity yet, ``charge`` at 0): idle, then the slew
        of ``slew_s`` s just before ``start``, then the activity. None
        where the charge falls below the minimum on the way, or would
        idling from ``end`` to ``horizon`` (the reserve that keeps every
        later choice open)."""
        if t_end is None:
            q, lo = self.advance(charge, 0.0, start, res.idle_power)
        else:
            turn = start - slew_s
            q, lo1 = self.advance(charge, t_end, turn, res.idle_power)
            q, lo2 = self.advance(q, turn, start, res.slewing_power)
            lo = min(lo1, lo2)
        q, lo3 = self.advance(q, start, end, load)
        _, lo4 = self.advance(q, end, horizon, res.idle_power)
        if min(lo, lo3, lo4) < self.minimum:
            return None
        return q


def _slew_s(slew, a_los: NDArray, b_los: NDArray) -> float:
    return float(slew.slew_time(a_los, b_los))


def schedule_downlinks(instance: Instance, plan: Plan, *,
                       threshold: float = 0.0) -> Plan:
    """``plan`` with downlinks added and the collects the storage or the
    battery cannot carry dropped, satellite by satellite.

    Parameters
    ----------
    instance
        An instance with onboard resources (``instance.onboard``); without
        them the plan is returned unchanged.
    plan
        A feasible plan of collects (its downlinks are replaced).
    threshold
        Share of the storage capacity that must be aboard before a
        downlink is taken (0: any data; satellites without a capacity
        downlink whenever data is aboard).

    Returns
    -------
    Plan
        A plan the scorer finds feasible: each satellite's collects in
        time order, its downlinks ascending.
    """
    ob = instance.onboard
    if ob is None:
        return plan
    if not 0.0 <= threshold <= 1.0 or math.isnan(threshold):
        raise ValueError(f"threshold must be in [0, 1], got {threshold}")
    c, d = instance.collects, ob.downlinks
    sat_of = instance.collect_satellite
    keep_c: list[NDArray[np.int64]] = []
    keep_d: list[int] = []
    # the downlinks' worth: a slot feasible in no planning scenario is
    # never taken
    useful = ob.feasible.any(axis=1)
    for s in range(instance.num_satellites):
        mine = plan.collects[sat_of[plan.collects] == s]
        mine = mine[np.argsort(c.start[mine], kind="stable")]
        res = ob.resources[s]
        slots = np.flatnonzero((d.satellite == s) & useful)
        if not res.is_modelled and slots.size == 0:
            keep_c.append(mine)
            continue
        kc, kd = _walk(instance, s, res, mine, slots, threshold)
        keep_c.append(kc)
        keep_d += kd
    collects = np.concatenate([np.zeros(0, np.int64), *keep_c])
    out = replace(plan, collects=collects, satellites=(),
                  sequence_lengths=(),
                  downlinks=np.asarray(sorted(keep_d), dtype=np.int64))
    return out.with_sequences(instance) if plan.satellites else out


def _walk(instance: Instance, s: int, res: Resources,
          collects: NDArray[np.int64], slots: NDArray[np.int64],
          threshold: float) -> tuple[NDArray[np.int64], list[int]]:
    """One satellite's walk in time order (see :func:`schedule_downlinks`)."""
    ob = instance.onboard
    assert ob is not None
    c, d = instance.collects, ob.downlinks
    slew = instance.satellites.slew(s)  # type: ignore[union-attr]
    ecl = ob.eclipses
    m = ecl.satellite == s
    battery = (Battery(res, ecl.start[m], ecl.end[m])
               if res.models_power else None)
    # the limits are met exactly (a store filled to the bit is full, not
    # over): the scorer's relative tolerance (activities.RTOL) absorbs
    # the rounding of summing in another order
    cap = res.storage_capacity
    rate = res.downlink_rate or 0.0
    horizon = float(instance.meta.horizon)
    # state at the end of the last kept activity
    t_end, los_end = -math.inf, None
    stored = float(res.initial_storage)
    charge = (float(res.initial_charge if res.initial_charge is not None
                    else res.battery_capacity or 0.0))
    kept_c: list[int] = []
    kept_d: list[int] = []
    ic = 0

    def reach(start: float, los_start: NDArray, length: float, load: float
              ) -> tuple[bool, float]:
        """Whether an activity can follow the last kept one, and the
        charge at its end."""
        gap = 0.0 if los_end is None else _slew_s(slew, los_end, los_start)
        if t_end + gap > start + 1e-9:
            return False, charge
        if battery is None:
            return True, charge
        q = battery.follow(res, charge, None if los_end is None else t_end,
                           gap, start, start + length, load, horizon)
        return (False, charge) if q is None else (True, q)

    def data_of(a: int) -> float:
        return res.data_per_collect(float(c.end[a] - c.start[a])) or 0.0

    def take_collects_before(t: float) -> None:
        """Keep or drop the planned collects that start before ``t``."""
        nonlocal ic, t_end, los_end, stored, charge
        while ic < collects.size and c.start[collects[ic]] < t:
            a = int(collects[ic])
            ic += 1
            ok, q = reach(float(c.start[a]), c.los_start[a],
                          float(c.end[a] - c.start[a]), res.imaging_power)
            data = data_of(a)
            if ok and (cap is None or stored + data <= cap):
                kept_c.append(a)
                t_end, los_end = float(c.end[a]), c.los_end[a]
                stored += data
                charge = q

    for j in slots:
        # collects that start before this slot come first
        take_collects_before(float(d.start[j]))
        if stored <= 0.0 or (cap is not None and stored <= threshold * cap):
            continue
        ok, q = reach(float(d.start[j]), d.los_start[j],
                      float(d.end[j] - d.start[j]), res.downlink_power)
        if not ok:
            continue
        # the planned collects it would block: it gives way to them,
        # unless the storage is too full to hold the first of them anyway
        skip = ic
        while skip < collects.size and d.end[j] + _slew_s(
                slew, d.los_end[j], c.los_start[collects[skip]]) \
                > c.start[collects[skip]] + 1e-9:
            skip += 1
        if skip > ic:
            if cap is None or stored + data_of(int(collects[ic])) <= cap:
                continue
            ic = skip
        kept_d.append(int(j))
        t_end, los_end = float(d.end[j]), d.los_end[j]
        stored = max(0.0, stored - rate * float(d.end[j] - d.start[j]))
        charge = q
    take_collects_before(math.inf)
    return np.asarray(kept_c, dtype=np.int64), kept_d
