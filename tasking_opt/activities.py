"""A plan's activities on board: each satellite's timeline of collects and
downlinks, its storage and battery over the day, and which images reach
the ground in each scenario (docs/resources.md).

The rules are those of the onboard-resources specification (issue 28):

* **Timeline** (rule 2). A satellite's planned collects and downlinks
  merged by start time (a collect before a downlink on a tie). Between
  consecutive activities ``a, b``: ``end_a + slew_time(los_end_a,
  los_start_b) <= start_b`` with the satellite's own slew model;
  collect-to-collect pairs are judged by the instance's transitions
  (:func:`tasking_opt.evaluate.is_feasible`).
* **Storage** (rule 3, satellites whose ``Resources.models_data``). A
  collect adds ``data_per_collect(end - start)`` bit at its start (the
  conservative side); a downlink removes ``min(stored, downlink_rate x
  (end - start))`` at its end. Events are taken in time order, ties in
  timeline order. The nominal profile assumes every planned downlink
  succeeds; it must never exceed ``storage_capacity``.
* **Delivery** (rule 4). In scenario ``k`` the camera records every
  planned collect; data leaves first in, first out; a downlink infeasible
  in ``k`` moves nothing; a collect that would push storage above
  capacity is not recorded in ``k`` (lost). An image is delivered in
  ``k`` when all its bits have left by the horizon's end. Satellites that
  do not model data deliver every collect.
* **Battery** (rule 5, satellites whose ``Resources.models_power``).
  ``charge(t) = initial_charge + integral(solar_power x sunlit - load)``,
  capped at ``battery_capacity``; sunlit means outside the satellite's
  eclipses. Loads: ``imaging_power`` during collects, ``downlink_power``
  during downlinks, ``slewing_power`` for ``slew_time`` seconds right
  before each activity that has a predecessor (the satellite holds its
  attitude, or points at the sun, until it turns to the next activity
  just in time), ``idle_power`` otherwise.
  Power is constant between breakpoints (activity, slew and eclipse
  edges, and the instants the battery fills), so the charge is linear
  between them and its minimum lies at one.

Profiles are polylines: ``plt.plot(p.time, p.value)`` draws one; a jump
of storage is two points at one time.

Levels are compared with a relative tolerance of ``1e-9`` (at least
``1e-9`` absolute), so that sums of equal data volumes that fill the
storage exactly are not read as an overflow.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from .instance import Instance
from .onboard import Onboard, Resources
from .plan import Plan

__all__ = [
    "COLLECT",
    "DOWNLINK",
    "Delivery",
    "Profile",
    "Timeline",
    "battery_low",
    "battery_profile",
    "delivery",
    "exceeds",
    "nominal_storage",
    "storage_profile",
    "timeline",
    "timelines",
]

#: :attr:`Timeline.kind` of a collect
COLLECT = 0
#: :attr:`Timeline.kind` of a downlink
DOWNLINK = 1
#: relative tolerance on storage and charge levels (see the module notes)
RTOL = 1e-9


def _slack(level: float | NDArray) -> float | NDArray:
    """What a level may exceed a bound by and still meet it."""
    return RTOL * np.maximum(1.0, np.abs(level))


def exceeds(level: NDArray, bound: float) -> NDArray[np.bool_]:
    """Whether ``level`` lies above ``bound`` beyond the tolerance
    (:data:`RTOL`).

    Examples
    --------
    >>> exceeds(np.array([0.1 + 0.2, 0.31]), 0.3).tolist()
    [False, True]
    """
    return np.asarray(level) > bound + _slack(bound)


@dataclass(frozen=True, eq=False)
class Timeline:
    """One satellite's planned activities, merged by start time.

    Parameters
    ----------
    satellite
        The satellite's index in the instance's satellites table.
    kind
        ``(A,)`` :data:`COLLECT` or :data:`DOWNLINK`.
    index
        ``(A,)`` the collect's or the downlink's index in the instance.
    start, end
        ``(A,)`` the activity's interval, s since the epoch.
    los_start, los_end
        ``(A, 3)`` the line of sight at start and end.
    slew
        ``(A,)`` slew and settle time from each activity to the next, s
        (0 after the last): the satellite's own slew model on the lines of
        sight.
    """

    satellite: int
    kind: NDArray[np.int8]
    index: NDArray[np.int64]
    start: NDArray[np.float64]
    end: NDArray[np.float64]
    los_start: NDArray[np.float64]
    los_end: NDArray[np.float64]
    slew: NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.kind.shape[0])

    def name(self, i: int) -> str:
        """``"collect 7"`` or ``"downlink 2"`` for activity ``i``."""
        what = "collect" if self.kind[i] == COLLECT else "downlink"
        return f"{what} {int(self.index[i])}"


def _onboard(instance: Instance) -> Onboard:
    if instance.onboard is None:
        raise ValueError(f"instance {instance.name!r} models no onboard "
                         "resources (instance.onboard is None)")
    return instance.onboard


def timeline(plan: Plan, instance: Instance, satellite: int) -> Timeline:
    """The planned collects and downlinks of ``satellite``, by start.

    Collect indices outside the instance are left out (the scorer names
    them); downlinks need ``instance.onboard`` when the plan holds any.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> tl = timeline(Plan([2, 0]), chain_instance(3), 0)
    >>> tl.index.tolist(), tl.start.tolist()
    ([0, 2], [0.0, 20.0])
    """
    idx = plan.collects[(plan.collects >= 0)
                        & (plan.collects < instance.num_collects)]
    idx = idx[instance.collect_satellite[idx] == satellite]
    c = instance.collects
    parts = [(np.full(idx.size, COLLECT, np.int8), idx, c.start[idx],
              c.end[idx], c.los_start[idx], c.los_end[idx])]
    if plan.downlinks.size:
        d = _onboard(instance).downlinks
        dl = plan.downlinks[(plan.downlinks >= 0) & (plan.downlinks < len(d))]
        dl = dl[d.satellite[dl] == satellite]
        parts.append((np.full(dl.size, DOWNLINK, np.int8), dl, d.start[dl],
                      d.end[dl], d.los_start[dl], d.los_end[dl]))
    kind, index, start, end, los0, los1 = (np.concatenate(a) for a in
                                           zip(*parts, strict=True))
    order = np.lexsort((kind, start))
    kind, index, start, end = (a[order] for a in (kind, index, start, end))
    los0, los1 = los0[order].reshape(-1, 3), los1[order].reshape(-1, 3)
    slew = np.zeros(kind.size)
    if kind.size > 1:
        model = instance.satellites.slew(satellite)  # type: ignore[union-attr]
        slew[:-1] = model.slew_time(los1[:-1], los0[1:])
    return Timeline(int(satellite), kind, index.astype(np.int64), start,
                    end, los0, los1, slew)


def timelines(plan: Plan, instance: Instance) -> tuple[Timeline, ...]:
    """:func:`timeline` of every satellite, in the satellites' order."""
    return tuple(timeline(plan, instance, s)
                 for s in range(instance.num_satellites))


@dataclass(frozen=True, eq=False)
class Profile:
    """A resource level over the day, as a polyline.

    Parameters
    ----------
    satellite
        The satellite's index.
    time
        ``(P,)`` breakpoints, s, non-decreasing from 0 to the horizon (a
        jump is two points at one time).
    value
        ``(P,)`` the level there: bit for storage, J for the battery;
        linear in between.
    capacity
        The upper limit (``None``: unlimited storage).
    minimum
        The lower limit (0 for storage).
    unit
        ``"bit"`` or ``"J"``.
    """

    satellite: int
    time: NDArray[np.float64]
    value: NDArray[np.float64]
    capacity: float | None
    minimum: float
    unit: str


def _resources(instance: Instance, satellite: int) -> Resources:
    return _onboard(instance).resources[satellite]


def _storage_events(tl: Timeline, res: Resources
                    ) -> tuple[NDArray, NDArray, NDArray]:
    """Storage events in the order they happen: (activity, time, amount),
    amount > 0 added by a collect at its start, < 0 the volume a downlink
    may move at its end (``-rate x duration``)."""
    dur = tl.end - tl.start
    is_collect = tl.kind == COLLECT
    size = np.zeros(len(tl))
    if is_collect.any():
        if res.collect_data is not None:
            size[is_collect] = res.collect_data
        else:
            size[is_collect] = res.payload_rate * dur[is_collect]
    rate = 0.0 if res.downlink_rate is None else res.downlink_rate
    amount = np.where(is_collect, size, -rate * dur)
    when = np.where(is_collect, tl.start, tl.end)
    order = np.argsort(when, kind="stable")
    return order, when[order], amount[order]


def _stored(initial: float, amount: NDArray) -> NDArray[np.float64]:
    """Level after each event when every collect is recorded and every
    downlink moves ``min(stored, volume)``: the running sum reflected at
    zero, ``S_i - min(0, min_{j <= i} S_j)``."""
    run = initial + np.cumsum(amount)
    return run - np.minimum(0.0, np.minimum.accumulate(run)) \
        if run.size else run


def nominal_storage(tl: Timeline, res: Resources
                    ) -> tuple[NDArray, NDArray, NDArray]:
    """Planned storage after each event: (activity, time, level), in the
    order the events happen (every planned downlink succeeds)."""
    order, when, amount = _storage_events(tl, res)
    return order, when, _stored(res.initial_storage, amount)


def storage_profile(plan: Plan, instance: Instance, satellite: int
                    ) -> Profile | None:
    """Planned storage of ``satellite`` over the day (every planned
    downlink succeeds); ``None`` when the satellite does not model data.
    """
    res = _resources(instance, satellite)
    if not res.models_data:
        return None
    tl = timeline(plan, instance, satellite)
    _, when, level = nominal_storage(tl, res)
    before = np.concatenate([[res.initial_storage], level[:-1]])
    time = np.concatenate([[0.0], np.repeat(when, 2),
                           [instance.meta.horizon]])
    value = np.concatenate([[res.initial_storage],
                            np.column_stack([before, level]).reshape(-1),
                            [level[-1] if level.size
                             else res.initial_storage]])
    return Profile(int(satellite), time, value, res.storage_capacity, 0.0,
                   "bit")


def _power_segments(tl: Timeline, res: Resources, onboard: Onboard,
                    horizon: float) -> tuple[NDArray, NDArray]:
    """Breakpoints ``(P,)`` over ``[0, horizon]`` and the net power
    ``(P - 1,)`` (charging minus load, W) on each segment between them."""
    n = len(tl)
    # the slew into each activity ends as it starts (none into the first)
    slew_start = tl.start.copy()
    if n > 1:
        slew_start[1:] -= tl.slew[:-1]
    ecl = onboard.eclipses
    mine = ecl.satellite == tl.satellite
    e0, e1 = ecl.start[mine], ecl.end[mine]
    cuts = np.concatenate([[0.0, horizon], tl.start, tl.end, slew_start,
                           e0, e1])
    t = np.unique(np.clip(cuts, 0.0, horizon))
    mid = 0.5 * (t[:-1] + t[1:])
    # the activity started last before each segment: it covers the
    # segment, or the slew into the next activity does, or nothing
    i = np.searchsorted(tl.start, mid, side="right") - 1
    started = i >= 0
    j = np.where(started, i, 0)
    load = np.full(mid.size, res.idle_power)
    if n:
        busy = started & (mid < tl.end[j])
        nxt = np.minimum(i + 1, n - 1)
        slewing = started & ~busy & (i + 1 < n) & (mid >= slew_start[nxt])
        act = np.where(tl.kind[j] == COLLECT, res.imaging_power,
                       res.downlink_power)
        load = np.where(busy, act, np.where(slewing, res.slewing_power,
                                            load))
    k = np.searchsorted(e0, mid, side="right") - 1
    shadow = (k >= 0) & (mid < e1[np.maximum(k, 0)]) if e0.size else \
        np.zeros(mid.size, bool)
    return t, np.where(shadow, 0.0, res.solar_power) - load


def _charge(t: NDArray, power: NDArray, start: float, capacity: float
            ) -> tuple[NDArray, NDArray]:
    """Charge at the breakpoints ``t`` and at the instants the battery
    fills, merged in time order: (time, charge)."""
    run = start + np.concatenate([[0.0], np.cumsum(power * np.diff(t))])
    # excess solar energy is lost: the walk reflected at the capacity,
    # S_i - max(0, max_{j <= i} (S_j - capacity))
    charge = run - np.maximum(0.0, np.maximum.accumulate(run - capacity))
    fills = (charge[:-1] < capacity) & (power > 0) & \
        (charge[:-1] + power * np.diff(t) > capacity)
    t_fill = t[:-1][fills] + (capacity - charge[:-1][fills]) / power[fills]
    time = np.concatenate([t, t_fill])
    value = np.concatenate([charge, np.full(t_fill.size, capacity)])
    order = np.argsort(time, kind="stable")
    return time[order], value[order]


def battery_profile(plan: Plan, instance: Instance, satellite: int
                    ) -> Profile | None:
    """Battery charge of ``satellite`` over the day on the plan as
    commanded (nominal geometry); ``None`` when power is not modelled."""
    res = _resources(instance, satellite)
    if not res.models_power:
        return None
    tl = timeline(plan, instance, satellite)
    t, power = _power_segments(tl, res, _onboard(instance),
                               instance.meta.horizon)
    cap = float(res.battery_capacity)  # type: ignore[arg-type]
    start = cap if res.initial_charge is None else res.initial_charge
    time, value = _charge(t, power, start, cap)
    return Profile(int(satellite), time, value, cap, res.minimum_charge, "J")


def battery_low(plan: Plan, instance: Instance, satellite: int
                ) -> tuple[float, str] | None:
    """When and in what the battery of ``satellite`` first falls below
    its minimum: ``(time, "during collect 3")``; ``None`` when it never
    does (or power is not modelled)."""
    prof = battery_profile(plan, instance, satellite)
    if prof is None:
        return None
    low = prof.value < prof.minimum - _slack(prof.minimum)
    if not low.any():
        return None
    i = int(np.flatnonzero(low)[0])  # > 0: the start meets the minimum
    t0, t1 = prof.time[i - 1], prof.time[i]
    c0, c1 = prof.value[i - 1], prof.value[i]
    at = float(t0 + (c0 - prof.minimum) / (c0 - c1) * (t1 - t0))
    tl = timeline(plan, instance, satellite)
    j = int(np.searchsorted(tl.start, at, side="right")) - 1
    if j < 0:
        what = "before its first activity"
    elif at < tl.end[j]:
        what = f"during {tl.name(j)}"
    elif j + 1 < len(tl) and at >= tl.start[j + 1] - tl.slew[j]:
        what = f"slewing to {tl.name(j + 1)}"
    else:
        what = f"after {tl.name(j)}"
    return at, what


@dataclass(frozen=True, eq=False)
class Delivery:
    """Per planned collect and scenario: recorded and delivered.

    Rows follow ``plan.collects`` (a collect index outside the instance
    gets a row of ``False``); columns are the scenarios.

    Parameters
    ----------
    recorded
        ``(len(plan), S)`` bool: the image fitted in storage in the
        scenario (False: lost because storage was full).
    delivered
        ``(len(plan), S)`` bool: recorded and all its bits left by the
        horizon's end.
    """

    recorded: NDArray[np.bool_]
    delivered: NDArray[np.bool_]


@numba.njit(cache=True, nogil=True)
def _fifo(amount, is_collect, moves, initial, capacity
          ):  # pragma: no cover - compiled
    """First-in first-out storage of one satellite in every scenario.

    ``amount[e]``: bits a collect event adds or a downlink event may move
    (``> 0`` both); ``moves[e, k]``: the downlink is feasible in scenario
    ``k``. Returns per event and scenario whether a collect was recorded
    and whether all its bits had left at the end."""
    n, s = moves.shape
    recorded = np.zeros((n, s), dtype=np.bool_)
    delivered = np.zeros((n, s), dtype=np.bool_)
    last_bit = np.zeros((n, s))
    total = np.full(s, initial)  # bits ever held, oldest first
    sent = np.zeros(s)
    for e in range(n):
        a = amount[e]
        if is_collect[e]:
            for k in range(s):
                level = total[k] - sent[k] + a
                if level <= capacity + 1e-9 * max(1.0, abs(capacity)):
                    total[k] += a
                    recorded[e, k] = True
                    last_bit[e, k] = total[k]
        else:
            for k in range(s):
                if moves[e, k]:
                    sent[k] += min(total[k] - sent[k], a)
    for e in range(n):
        if is_collect[e]:
            for k in range(s):
                if recorded[e, k]:
                    end = last_bit[e, k]
                    delivered[e, k] = amount[e] == 0.0 or \
                        sent[k] >= end - 1e-9 * max(1.0, end)
    return recorded, delivered


def delivery(plan: Plan, instance: Instance,
             downlink_feasible: NDArray[np.bool_] | None = None) -> Delivery:
    """Which planned collects are recorded and delivered in each scenario.

    Parameters
    ----------
    plan, instance
        The plan and its instance (which must have onboard resources).
    downlink_feasible
        ``(num_downlinks, S)`` bool: downlink feasible in scenario ``k``;
        the planning scenarios' (``instance.onboard.feasible``) by default,
        or an evaluation set's ``downlink_feasible``.

    Returns
    -------
    Delivery
        Recorded and delivered, per planned collect and scenario. A
        satellite that does not model data records and delivers every
        collect.
    """
    ob = _onboard(instance)
    dfeas = ob.feasible if downlink_feasible is None else np.asarray(
        downlink_feasible, dtype=bool)
    if dfeas.ndim != 2 or dfeas.shape[0] != ob.num_downlinks:
        raise ValueError(f"downlink_feasible must be (num_downlinks="
                         f"{ob.num_downlinks}, S), got {dfeas.shape}")
    s = dfeas.shape[1]
    known = (plan.collects >= 0) & (plan.collects < instance.num_collects)
    recorded = np.zeros((len(plan), s), bool)
    delivered = np.zeros((len(plan), s), bool)
    # a collect's row in the plan (plans hold a collect at most once when
    # feasible; a repeated one shares the verdict of its first row)
    sat = np.full(len(plan), -1)
    sat[known] = instance.collect_satellite[plan.collects[known]]
    for sv, res in enumerate(ob.resources):
        rows = np.flatnonzero(sat == sv)
        if not rows.size:
            continue
        if not res.models_data:
            recorded[rows] = True
            delivered[rows] = True
            continue
        tl = timeline(plan, instance, sv)
        order, _, amount = _storage_events(tl, res)
        kind, index = tl.kind[order], tl.index[order]
        is_collect = kind == COLLECT
        moves = np.ones((len(tl), s), bool)
        moves[~is_collect] = dfeas[index[~is_collect]]
        rec, dlv = _fifo(np.abs(amount), is_collect, moves,
                         float(res.initial_storage),
                         np.inf if res.storage_capacity is None
                         else float(res.storage_capacity))
        # map events back to plan rows by collect index
        ci = index[is_collect]
        pos = np.searchsorted(ci, plan.collects[rows],
                              sorter=np.argsort(ci, kind="stable"))
        ev = np.flatnonzero(is_collect)[np.argsort(ci, kind="stable")[pos]]
        recorded[rows] = rec[ev]
        delivered[rows] = dlv[ev]
    return Delivery(recorded, delivered)
