"""Storage and battery in the tasking MDP's state; downlinks as actions.

On an instance with onboard resources (``instance.onboard``, see
docs/resources.md) the MDP planners' state holds, for each satellite, its
last activity (a collect or a downlink: the time and the pointing), the
data it stores (bit) and its battery charge (J), beside the collected
targets. An action is a collect or a downlink slot of the satellite (a
slot feasible in some planning scenario) that may follow the last
activity and starts within the look-ahead horizon after it ends.

The resources follow the scorer's rules (:mod:`tasking_opt.onboard`,
:mod:`tasking_opt.activities`): a collect stores
``data_per_collect(duration)`` at its start, a downlink moves
``min(stored, downlink_rate x duration)`` at its end; the battery charges
with the solar power outside the satellite's eclipses, capped at its
capacity, and carries the imaging, downlink, slewing (for the slew time
just before the activity it turns to) and idle loads. The charge is advanced by
:class:`~tasking_opt.solvers.downlinks.Battery`, the greedy repair's.

An action is pruned when it would overfill the storage, take the charge
below ``minimum_charge``, or leave the satellite unable to idle to the
horizon's end above the minimum (the reserve rule of
:func:`~tasking_opt.solvers.downlinks.schedule_downlinks`): every state
the search reaches is a plan the scorer finds feasible. Idling is not an
action of its own: the solar array charges whenever the satellite is
sunlit, so pointing at the sun is idling, and an action that starts
later carries the charge the idle time between brings (the root skips
ahead to the first action the satellite can afford, as it skips idle
gaps without resources).

With reward counted at collection a downlink earns nothing by itself; it
is worth the space it frees. :meth:`ResourceModel.downlink_value` prices
it by a price per bit: the satellite's mean ``p x reward`` per bit of its
collects, times the bits it moves (``"price"``, the default: about one
average collect per collect's worth of bits, as much early in the day as
late, since a store emptied at one contact takes the images of the next
revolution), or that times the share of the storage that is full before
the downlink (``"shadow"``: near zero while the storage is roomy), or
nothing (``"zero"``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...instance import Instance
from ..downlinks import Battery

__all__ = ["DOWNLINK_VALUES", "Aboard", "ResourceModel"]

#: Rules for the worth of a downlink under reward at collection:
#: ``shadow`` (a shadow price per bit, see the module notes) or ``zero``.
DOWNLINK_VALUES = ("price", "shadow", "zero")

_SCAN = 2048  # activities examined per block when skipping ahead


class Aboard(NamedTuple):
    """One satellite's state after its last activity.

    Parameters
    ----------
    last
        The last activity: -1 (none yet), a collect index ``< n``, or
        ``n + j`` for downlink ``j`` (``n`` collects).
    t_end
        Its end, s since the epoch (real clock; ``-inf`` for none).
    stored
        Data on board, bit.
    charge
        Battery charge at ``t_end``, J (0 when power is not modelled).
    """

    last: int
    t_end: float
    stored: float
    charge: float


class ResourceModel:
    """Actions and transitions of the MDP with onboard resources.

    Parameters
    ----------
    instance
        An instance with ``instance.onboard``.
    horizon
        Look-ahead ``h``, s: actions start at most ``h`` after the last
        activity ends.
    downlink_value
        :data:`DOWNLINK_VALUES`.
    probability
        ``"planning"`` (``p``: the share of planning scenarios where a
        collect is feasible) or ``"one"`` (``p = 1``).

    Examples
    --------
    >>> import numpy as np
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> from tasking_opt.onboard import (Downlinks, Eclipses, Onboard,
    ...                                  Resources, Stations)
    >>> inst = chain_instance(3)
    >>> los = np.array([[0.0, 0.0, -1.0]])
    >>> ob = Onboard((Resources(collect_data=1.0, storage_capacity=1.0,
    ...                         downlink_rate=1.0),),
    ...              Stations(("n",), [70.0], [20.0], [0.0], [5.0]),
    ...              Downlinks([0], [0], [4.0], [8.0], los, los),
    ...              np.ones((1, 10), bool), Eclipses.empty())
    >>> rm = ResourceModel(inst.replace(onboard=ob), 30.0)
    >>> s0 = rm.initial(0)
    >>> rm.actions(0, s0)[0].tolist()   # collects 0, 1, 2
    [0, 1, 2]
    >>> s1 = rm.actions(0, s0)[1][0]
    >>> rm.actions(0, s1)[0].tolist()   # full: the downlink (code 3 + 0)
    [3]
    """

    def __init__(self, instance: Instance, horizon: float,
                 downlink_value: str = "price",
                 probability: str = "planning") -> None:
        ob = instance.onboard
        if ob is None:
            raise ValueError(f"instance {instance.name!r} models no onboard "
                             "resources (instance.onboard is None)")
        if downlink_value not in DOWNLINK_VALUES:
            raise ValueError(f"unknown downlink value {downlink_value!r}")
        self.value_rule = downlink_value
        self.instance = instance
        self.horizon = float(horizon)
        self.day_end = float(instance.meta.horizon)
        c, d = instance.collects, ob.downlinks
        n = self.n = instance.num_collects
        self.start = np.concatenate([c.start, d.start])
        self.end = np.concatenate([c.end, d.end])
        self.los_start = np.concatenate([c.los_start, d.los_start]).reshape(
            -1, 3)
        self.los_end = np.concatenate([c.los_end, d.los_end]).reshape(-1, 3)
        self.target = c.target.astype(np.int64)
        self.p = (np.asarray(instance.p, dtype=float)
                  if probability == "planning" else np.ones(n))
        self.reward = np.asarray(instance.collect_reward, dtype=float)
        self.pv = self.p * self.reward
        self.sat_of = np.concatenate([instance.collect_satellite,
                                      d.satellite]).astype(np.int64)
        self.res = ob.resources
        self.slew = [instance.satellites.slew(s)  # type: ignore[union-attr]
                     for s in range(instance.num_satellites)]
        # data a collect stores (0 where data is not modelled)
        self.data = np.zeros(n)
        sat_c = instance.collect_satellite
        for s, r in enumerate(self.res):
            mine = sat_c == s
            if r.models_data and mine.any():
                dur = c.end[mine] - c.start[mine]
                self.data[mine] = (np.full(dur.size, r.collect_data)
                                   if r.collect_data is not None
                                   else r.payload_rate * dur)
        useful = ob.feasible.any(axis=1)
        ecl = ob.eclipses
        self.battery: list[Battery | None] = []
        self.activities: list[NDArray[np.int64]] = []
        self.volume = np.zeros(n + len(d))  # bits a downlink may move
        self.shadow = np.zeros(instance.num_satellites)
        for s, r in enumerate(self.res):
            m = ecl.satellite == s
            self.battery.append(Battery(r, ecl.start[m], ecl.end[m])
                                if r.models_power else None)
            cs = np.flatnonzero(sat_c == s)
            acts = [cs]
            # a downlink is offered only where it frees storage that a
            # later collect could use: data is modelled, the storage is
            # limited and some collect of the satellite starts after it
            if r.models_data and r.storage_capacity is not None and cs.size:
                last_start = float(c.start[cs].max())
                js = np.flatnonzero((d.satellite == s) & useful
                                    & (d.end < last_start))
                self.volume[n + js] = (r.downlink_rate or 0.0) * (
                    d.end[js] - d.start[js])
                acts.append(n + js)
                pos = self.data[cs] > 0
                if pos.any() and downlink_value != "zero":
                    self.shadow[s] = float(np.mean(self.pv[cs[pos]]
                                                   / self.data[cs[pos]]))
            a = np.concatenate(acts).astype(np.int64)
            # time order, collects before downlinks on a tie
            self.activities.append(a[np.lexsort((a, self.start[a]))])
        self._starts = [self.start[a] for a in self.activities]
        self._cache: dict[tuple[int, Aboard],
                          tuple[NDArray[np.int64], list[Aboard]]] = {}

    # -- states -------------------------------------------------------------
    def initial(self, s: int) -> Aboard:
        """Satellite ``s`` at the start of the day."""
        r = self.res[s]
        charge = (0.0 if r.battery_capacity is None else float(
            r.initial_charge if r.initial_charge is not None
            else r.battery_capacity))
        return Aboard(-1, -math.inf, float(r.initial_storage), charge)

    def is_collect(self, a: int) -> bool:
        return a < self.n

    def downlink_value(self, s: int, state: Aboard, a: int) -> float:
        """Worth of downlink ``a`` from ``state`` under reward at
        collection: the price per bit times the bits moved, for
        ``"shadow"`` times the share of the storage full too (module
        notes)."""
        cap = self.res[s].storage_capacity
        if not cap or self.shadow[s] == 0.0:
            return 0.0
        moved = min(state.stored, float(self.volume[a]))
        share = 1.0 if self.value_rule == "price" else state.stored / cap
        return float(self.shadow[s] * moved * share)

    # -- transitions --------------------------------------------------------
    def _reachable(self, s: int, state: Aboard, acts: NDArray[np.int64]
                   ) -> tuple[NDArray[np.int64], list[Aboard]]:
        """The activities of ``acts`` that may follow ``state`` within the
        resources, and the state after each."""
        if acts.size == 0:
            return acts, []
        r = self.res[s]
        n = self.n
        last = state.last
        is_c = acts < n
        ok = np.ones(acts.size, dtype=bool)
        if last >= 0:
            # slew between the lines of sight (the battery's slewing time
            # too); two collects in a row: the instance's transitions
            gap = np.asarray(self.slew[s].slew_time(
                self.los_end[last][None, :], self.los_start[acts]),
                dtype=float).reshape(-1)
            if last < n:
                ok[is_c] = self.instance.may_follow(last, acts[is_c])
                ok[~is_c] = (state.t_end + gap[~is_c]
                             <= self.start[acts[~is_c]] + 1e-9)
            else:
                ok = state.t_end + gap <= self.start[acts] + 1e-9
        else:
            gap = np.zeros(acts.size)
        cap = r.storage_capacity
        stored_after = np.full(acts.size, state.stored)
        data = np.zeros(acts.size)
        data[is_c] = self.data[acts[is_c]]
        stored_after[is_c] += data[is_c]
        if cap is not None:
            # full to the bit is allowed (the scorer's tolerance covers
            # the rounding of the sums)
            ok &= ~is_c | (stored_after <= cap)
        if (~is_c).any():
            # a downlink with nothing aboard frees nothing
            ok &= is_c | (state.stored > 0.0)
            stored_after[~is_c] = np.maximum(
                0.0, state.stored - self.volume[acts[~is_c]])
        keep = np.flatnonzero(ok)
        bat = self.battery[s]
        charge = np.full(keep.size, state.charge)
        if bat is not None and keep.size:
            a_k = acts[keep]
            charge = bat.follow_many(
                r, state.charge, None if last < 0 else state.t_end,
                gap[keep], self.start[a_k], self.end[a_k],
                np.where(a_k < n, r.imaging_power, r.downlink_power),
                self.day_end)
            fits = ~np.isnan(charge)
            keep, charge = keep[fits], charge[fits]
        out_s = [Aboard(int(acts[i]), float(self.end[acts[i]]),
                        float(stored_after[i]), float(q))
                 for i, q in zip(keep, charge, strict=True)]
        return acts[keep].astype(np.int64), out_s

    def actions(self, s: int, state: Aboard
                ) -> tuple[NDArray[np.int64], list[Aboard]]:
        """Satellite ``s``'s actions from ``state`` within the horizon (the
        targets not masked), in time order, and the state after each.

        From the start of the day the horizon counts from the satellite's
        first activity."""
        key = (s, state)
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        st = self._starts[s]
        if state.last < 0:
            t0 = float(st[0]) if st.size else 0.0
            lo = 0
        else:
            t0 = state.t_end
            lo = int(np.searchsorted(st, t0, side="left"))
        hi = int(np.searchsorted(st, t0 + self.horizon, side="right"))
        out = self._reachable(s, state, self.activities[s][lo:hi])
        if len(self._cache) > 200_000:
            self._cache.clear()  # pure: clearing changes no decision
        self._cache[key] = out
        return out

    def allowed(self, acts: NDArray[np.int64], taken: NDArray[np.bool_],
                extra: frozenset[int] = frozenset()) -> NDArray[np.bool_]:
        """Whether each activity may be taken: downlinks always, collects
        of targets neither in ``taken`` nor in ``extra``."""
        ok = np.ones(acts.size, dtype=bool)
        c = acts < self.n
        if c.any():
            t = self.target[acts[c]]
            okc = ~taken[t]
            for e in extra:
                okc &= t != e
            ok[c] = okc
        return ok

    def _may_afford(self, s: int, state: Aboard, acts: NDArray[np.int64]
                    ) -> NDArray[np.bool_]:
        """A necessary test, vectorised, that each activity fits the
        storage and the battery from ``state`` (:meth:`_reachable` decides):
        a collect must fit in the storage, a downlink find data aboard;
        where slewing draws at least the idle load, idling to the
        activity's start and then running it in sunlight must leave the
        charge the reserve asks at its end."""
        r = self.res[s]
        is_c = acts < self.n
        ok = np.ones(acts.size, dtype=bool)
        if r.storage_capacity is not None:
            ok &= ~is_c | (state.stored + self.data[np.where(is_c, acts, 0)]
                           <= r.storage_capacity)
        ok &= is_c | (state.stored > 0.0)
        bat = self.battery[s]
        if bat is None or r.slewing_power < r.idle_power or not ok.any():
            return ok
        t0 = 0.0 if state.last < 0 else state.t_end
        walk = bat.idle_walk(state.charge, t0, self.day_end, r.idle_power)
        start, end = self.start[acts], self.end[acts]
        load = np.where(is_c, r.imaging_power, r.downlink_power)
        best = walk.charges(start) + (r.solar_power - load) * (end - start)
        need = bat.reserves(end, self.day_end, r.idle_power)
        return ok & (best >= need - 1e-6 * max(1.0, bat.capacity))

    def root_actions(self, s: int, state: Aboard, taken: NDArray[np.bool_]
                     ) -> tuple[NDArray[np.int64], list[Aboard]]:
        """The actions of a committed state, skipping ahead: where none
        is open within the horizon, the horizon is re-anchored at the
        first activity the satellite can take (idle, and in sunlight
        charging, until then). Empty only when none is left."""
        acts, nxt = self.actions(s, state)
        ok = self.allowed(acts, taken)
        if ok.any():
            return acts[ok], [x for x, k in zip(nxt, ok, strict=True) if k]
        st = self._starts[s]
        lo = (0 if state.last < 0
              else int(np.searchsorted(st, state.t_end, side="left")))
        allc = self.activities[s]
        while lo < allc.size:
            blk = allc[lo:lo + _SCAN]
            blk = blk[self.allowed(blk, taken)]
            blk = blk[self._may_afford(s, state, blk)]
            a, _ = self._reachable(s, state, blk)
            if a.size:
                t1 = float(self.start[a[0]])
                i0 = int(np.searchsorted(st, t1, side="left"))
                i1 = int(np.searchsorted(st, t1 + self.horizon,
                                         side="right"))
                win = allc[i0:i1]
                a, nx = self._reachable(s, state,
                                        win[self.allowed(win, taken)])
                return a, nx
            lo += _SCAN
        return np.zeros(0, dtype=np.int64), []
