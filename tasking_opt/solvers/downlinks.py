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

__all__ = ["Battery", "IdleWalk", "schedule_downlinks"]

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
        self._reserve: dict[tuple[float, float], tuple[NDArray, NDArray]] \
            = {}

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

    def reserve(self, t: float, horizon: float, idle: float) -> float:
        """The least charge at ``t`` from which idling (``idle`` W) to
        ``horizon`` keeps the charge at or above the minimum (``inf``
        where none does): the same verdict as :meth:`advance`'s lowest
        charge, read off a table instead of walked.

        Backwards over the eclipse edges: on a piece of net power ``p``
        and length ``L`` the charge needed at its start is ``max(minimum,
        R_end - p L)``, infinite above the capacity (and so before it):
        where the need at a piece's end can be met at all, a charge
        capped on the way ends the piece at the capacity, above it.
        """
        return float(self.reserves(np.array([t]), horizon, idle)[0])

    def advance_many(self, charge: NDArray, t0: NDArray, t1: NDArray,
                     load: NDArray | float
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """:meth:`advance` on many intervals at once: the charge at each
        ``t1`` and the lowest over each ``[t0, t1]``, one numpy step per
        eclipse edge crossed."""
        q = np.array(charge, dtype=np.float64)
        t = np.array(t0, dtype=np.float64)
        t1 = np.asarray(t1, dtype=np.float64)
        load = np.broadcast_to(np.asarray(load, dtype=np.float64), t.shape)
        lo = q.copy()
        n = self.start.size
        i = np.searchsorted(self.end, t, side="right")
        active = t < t1
        while active.any():
            has = i < n
            j = np.minimum(i, max(n - 1, 0))
            st = np.where(has, self.start[j] if n else np.inf, np.inf)
            en = np.where(has, self.end[j] if n else np.inf, np.inf)
            dark = has & (st <= t)
            nxt = np.minimum(np.where(dark, en, st), t1)
            power = np.where(dark, 0.0, self.solar) - load
            step = np.minimum(self.capacity, q + power * (nxt - t))
            q = np.where(active, step, q)
            lo = np.where(active, np.minimum(lo, q), lo)
            i = np.where(active & dark, i + 1, i)
            t = np.where(active, nxt, t)
            active = t < t1
        return q, lo

    def follow_many(self, res: Resources, charge: float,
                    t_end: float | None, slew_s: NDArray, start: NDArray,
                    end: NDArray, load: NDArray, horizon: float,
                    walk: IdleWalk | None = None) -> NDArray[np.float64]:
        """:meth:`follow` for many next activities from one state: the
        charge at each one's end, NaN where :meth:`follow` says None."""
        start = np.asarray(start, dtype=np.float64)
        turn = start if t_end is None else start - np.asarray(slew_s)
        if walk is None:
            walk = self.idle_walk(charge, 0.0 if t_end is None else t_end,
                                  horizon, res.idle_power)
        q, lo = walk.charges(turn), walk.lows(turn)
        if t_end is not None:
            q, lo2 = self.advance_many(q, turn, start, res.slewing_power)
            lo = np.minimum(lo, lo2)
        q, lo3 = self.advance_many(q, start, end, load)
        ok = (np.minimum(lo, lo3) >= self.minimum) & \
            (q >= self.reserves(end, horizon, res.idle_power))
        return np.where(ok, q, np.nan)

    def reserves(self, t: NDArray, horizon: float, idle: float
                 ) -> NDArray[np.float64]:
        """:meth:`reserve` at each of ``t`` (sorted or not)."""
        key = (float(horizon), float(idle))
        if key not in self._reserve:
            self._reserve[key] = self._reserve_table(*key)
        knots, need = self._reserve[key]
        t = np.asarray(t, dtype=np.float64)
        i = np.clip(np.searchsorted(knots, t, side="right"), 1,
                    knots.size - 1)
        power = self._net_power(0.5 * (knots[i - 1] + knots[i]), idle)
        with np.errstate(invalid="ignore"):
            out = np.maximum(self.minimum, need[i] - power * (knots[i] - t))
        return np.where(t >= horizon, self.minimum, out)

    def _net_power(self, t: NDArray, idle: float) -> NDArray[np.float64]:
        """Solar power (nothing in an eclipse) less ``idle`` at each of
        the instants ``t``."""
        k = np.searchsorted(self.start, t, side="right") - 1
        dark = (k >= 0) & (t < self.end[np.maximum(k, 0)]) \
            if self.start.size else np.zeros(np.shape(t), bool)
        return np.where(dark, 0.0, self.solar) - idle

    def _reserve_table(self, horizon: float, idle: float
                       ) -> tuple[NDArray, NDArray]:
        edges = np.concatenate([self.start, self.end])
        knots = np.unique(np.concatenate(
            [[0.0, horizon], edges[(edges > 0.0) & (edges < horizon)]]))
        gain = self._net_power(0.5 * (knots[:-1] + knots[1:]), idle) \
            * np.diff(knots)
        need = np.empty(knots.size)
        need[-1] = self.minimum
        for i in range(knots.size - 2, -1, -1):
            need[i] = max(self.minimum, need[i + 1] - gain[i])
            if need[i] > self.capacity:
                # no charge meets it: the battery holds no more
                need[i] = np.inf
        return knots, need

    def idle_walk(self, charge: float, t0: float, horizon: float,
                  idle: float) -> IdleWalk:
        """The charge idling (``idle`` W) from ``charge`` at ``t0`` to
        ``horizon``, walked once over the eclipse edges so that many
        stopping times can be read off it (:class:`IdleWalk`)."""
        edges = np.concatenate([self.start, self.end])
        knots = np.unique(np.concatenate(
            [[t0, max(t0, horizon)], edges[(edges > t0) & (edges < horizon)]]))
        power = self._net_power(0.5 * (knots[:-1] + knots[1:]), idle)
        run = charge + np.concatenate([[0.0],
                                       np.cumsum(power * np.diff(knots))])
        # capped at the capacity: the walk reflected at it
        value = run - np.maximum(0.0, np.maximum.accumulate(
            run - self.capacity))
        return IdleWalk(knots, value, np.minimum.accumulate(value), power,
                        self.capacity)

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
        turn = start if t_end is None else start - slew_s
        q, lo = self.advance(charge, 0.0 if t_end is None else t_end, turn,
                             res.idle_power)
        if t_end is not None:
            q, lo2 = self.advance(q, turn, start, res.slewing_power)
            lo = min(lo, lo2)
        q, lo3 = self.advance(q, start, end, load)
        if min(lo, lo3) < self.minimum or \
                q < self.reserve(end, horizon, res.idle_power):
            return None
        return q


class IdleWalk:
    """A battery's charge idling from one state: at each knot (the state's
    time and the eclipse edges after it) the charge, the lowest charge so
    far and the net power of the piece that follows."""

    def __init__(self, knots: NDArray, value: NDArray, low: NDArray,
                 power: NDArray, capacity: float) -> None:
        self.knots, self.value, self.low = knots, value, low
        self.power, self.capacity = power, capacity

    def _piece(self, t: NDArray) -> tuple[NDArray, NDArray]:
        k = self.knots
        t = np.maximum(np.asarray(t, dtype=np.float64), k[0])
        return t, np.clip(np.searchsorted(k, t, side="right") - 1, 0,
                          max(k.size - 2, 0))

    def charges(self, t: NDArray) -> NDArray[np.float64]:
        """Charge at each of ``t`` (as :meth:`Battery.advance` from the
        walk's start; ``t`` before it: its start)."""
        t, i = self._piece(t)
        if self.power.size == 0:
            return np.full(t.size, float(self.value[0]))
        return np.minimum(self.capacity, self.value[i]
                          + self.power[i] * (t - self.knots[i]))

    def lows(self, t: NDArray) -> NDArray[np.float64]:
        """Lowest charge up to each of ``t`` (the second value of
        :meth:`Battery.advance`)."""
        _, i = self._piece(t)
        return np.minimum(self.low[i], self.charges(t))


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
