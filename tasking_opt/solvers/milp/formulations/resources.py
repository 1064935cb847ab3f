"""Onboard resources as MILP rows: downlinks, storage and battery.

On an instance with onboard resources (``instance.onboard``,
:mod:`tasking_opt.onboard`) :class:`ResourceRows` adds to any formulation
(its collect block ``x`` first) what the scorer's rules ask of a plan,
satellite by satellite (the rules of the onboard-resources specification,
issue 28):

* **Downlinks.** A binary ``y_d`` per downlink slot of a satellite whose
  storage is limited (``Resources.models_data`` and a
  ``storage_capacity``): only there can a downlink make a plan of collects
  feasible, and the objective (reward at collection) does not pay for one.
  Every such slot is a candidate, also one feasible in no planning
  scenario: the scorer's storage check is nominal (every planned downlink
  succeeds).
* **Slew rule across activities** (rule 2). Activities are at fixed times
  and a satellite's slew time ``settle + angle / rate`` obeys the triangle
  inequality, so a set of activities may be flown exactly when every pair
  may follow in time order: ``end_a + slew(los_end_a, los_start_b) <=
  start_b``. Pairs of collects are the formulation's (the instance's
  transitions); every incompatible pair with a downlink is in one row:
  activities that overlap in time hold a common instant and make one
  clique row per such instant (``sum <= 1``), the other incompatible
  pairs (a slew too long for the gap) one pair row each.
* **Storage** (rule 3). A continuous ``moved_d <= rate x duration x y_d``
  and one level column per storage event in the scorer's order (a
  collect's data at its start, a downlink's at its end; a downlink first
  on a tie): ``level_k = level_{k-1} + data x_c`` or ``level_{k-1} -
  moved_d``, ``0 <= level_k <= storage_capacity``. Exact: the scorer's
  ``min(stored, volume)`` is the largest amount a downlink can move, so a
  plan is feasible for the scorer exactly when some ``moved`` fits the
  rows (the scorer's levels are never above the model's).
* **Battery** (rule 5). A charge column ``E_j`` at each breakpoint of the
  satellite (every candidate activity's start and end, the eclipse edges,
  0 and the horizon); between two breakpoints the load is constant, so
  ``E_{j+1} <= E_j + (solar x sunlit - idle x length - sum_a (P_a - idle)
  x length x x_a)``, ``minimum_charge <= E_j <= battery_capacity``,
  ``E_0 = initial_charge``. Exact for the capped dynamics: the true charge
  ``min(capacity, E_j + net_j)`` is the largest sequence the rows admit,
  and the minimum of the charge lies at a breakpoint.
* **Slewing load.** The scorer charges ``slewing_power`` for ``slew_time``
  s right before each activity that has a predecessor, which depends on
  which activity precedes which: the clique and pairwise models have no
  arcs for that. Where ``slewing_power == idle_power`` there is nothing to
  model (exact). Where ``slewing_power < idle_power`` slews are charged as
  idle (conservative: the model's load is never below the true one).
  Where ``slewing_power > idle_power`` each activity ``b`` may slew over
  ``[start_b - s_b, start_b]``, ``s_b`` its longest slew from any activity
  that may precede it: a ``w_j in [0, 1]`` per segment, ``w_j >= x_b +
  earlier_b - 1 - sum_{c in S} x_c`` for each segment ``j`` of that
  window, ``S`` the activities that start before ``b`` and end after
  ``t_j`` (``b``'s predecessor then ends after segment ``j``, and so does
  the start of ``b``'s slew), ``earlier_b`` whether some activity before
  ``b`` is taken (``earlier_i >= x_{i-1}``, ``earlier_i >= earlier_{i-1}``
  in start order); ``(slewing_power - idle_power) x length x w_j`` of
  load. Conservative only where the predecessor's slew is shorter than
  ``s_b``: never a plan the scorer refuses, but possibly a refusal of one
  it allows, so the model's bound is not one of the resource problem
  (:attr:`ResourceRows.exact` says which case holds). With ``relaxed`` the
  load outside the activities is the lesser of idle and slewing power and
  there are no windows: a relaxation, whose bound holds.

The objective is untouched: the reward at collection (the scorer's
default ``reward_at``).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ....instance import Instance
from ....onboard import Onboard, Resources
from ....plan import Plan
from ....transitions import ranges
from ...paths.restricted import LocalStructure
from .model import LinearModel

__all__ = ["RTOL", "ResourceRows", "models_resources", "plan_fits"]

#: Relative tolerance of the scorer on storage and charge levels.
RTOL = 1e-9


def models_resources(instance: Instance) -> bool:
    """Whether the instance has onboard resources that shape a plan: some
    satellite with resources modelled, or downlinks.

    Examples
    --------
    >>> from tasking_opt.engine.synthetic import chain_instance
    >>> models_resources(chain_instance(3))
    False
    """
    ob = instance.onboard
    return ob is not None and (
        any(r.is_modelled for r in ob.resources) or len(ob.downlinks) > 0)


def _stores(res: Resources) -> bool:
    """Whether the satellite's storage can refuse a plan (downlinks help)."""
    return res.models_data and res.storage_capacity is not None


@dataclass
class _Satellite:
    """One satellite's activities in the model and its column offsets."""

    s: int
    res: Resources
    coll: NDArray[np.int64]      # local collect indices, by start
    dl: NDArray[np.int64]        # modelled downlinks (global), by start
    y: int = -1                  # first y column of this satellite
    moved: int = -1
    level: int = -1
    # storage events: kind (0 downlink, 1 collect), position in coll / dl
    ev_kind: NDArray = field(default_factory=lambda: np.zeros(0, np.int64))
    ev_pos: NDArray = field(default_factory=lambda: np.zeros(0, np.int64))
    unit: float = 1.0            # bits per storage unit of the model
    charge: int = -1
    initial_charge: float = 0.0
    idle: float = 0.0            # the load outside activities and slews
    slewing: int = -1
    t: NDArray = field(default_factory=lambda: np.zeros(0))
    base: NDArray = field(default_factory=lambda: np.zeros(0))
    # battery coverage: (segment, activity column, coefficient per s)
    cov_seg: NDArray = field(default_factory=lambda: np.zeros(0, np.int64))
    cov_col: NDArray = field(default_factory=lambda: np.zeros(0, np.int64))
    cov_val: NDArray = field(default_factory=lambda: np.zeros(0))
    # slewing windows: (segment, activity column)
    win_seg: NDArray = field(default_factory=lambda: np.zeros(0, np.int64))
    win_col: NDArray = field(default_factory=lambda: np.zeros(0, np.int64))
    win_earlier: NDArray = field(default_factory=lambda: np.zeros(0,
                                                                  np.int64))
    win_row: NDArray = field(default_factory=lambda: np.zeros(0, np.int64))
    win_member: NDArray = field(default_factory=lambda: np.zeros(0,
                                                                 np.int64))
    earlier: int = -1
    earlier_col: NDArray = field(default_factory=lambda: np.zeros(0, np.int64))
    act_cols: NDArray = field(default_factory=lambda: np.zeros(0, np.int64))


def _compatible(end_a: NDArray, los_a: NDArray, start_b: NDArray,
                los_b: NDArray, slew) -> NDArray[np.bool_]:
    """``b`` may follow ``a`` (the scorer's comparison, no tolerance)."""
    return ~(end_a + slew.slew_time(los_a, los_b) > start_b)


class ResourceRows:
    """The resource columns and rows of one model (module docstring).

    Parameters
    ----------
    instance
        An instance with onboard resources.
    ls
        The local structure of the model's collects (``x`` block).
    relaxed
        Charge every moment outside the activities at the lesser of the
        idle and slewing powers, with no slewing windows: a relaxation
        (the model's load is never above the true one), whose bound holds
        for the resource problem where the conservative model's does not.
    battery
        Build the battery rows (False: leave them out, a relaxation).
    """

    def __init__(self, instance: Instance, ls: LocalStructure,
                 relaxed: bool = False, battery: bool = True) -> None:
        assert instance.onboard is not None
        self.instance = instance
        self.onboard: Onboard = instance.onboard
        self.ls = ls
        self.relaxed = relaxed
        self.with_battery = battery
        self.sats: list[_Satellite] = []
        self.num_downlinks = 0
        self.num_conflict_rows = 0
        #: the model is exact (slewing_power equals idle_power wherever
        #: power is modelled): neither conservative nor relaxed
        self.exact = True

    def _slew_model(self, s: int) -> Any:
        return self.instance.satellites.slew(s)  # type: ignore[union-attr]

    # -- building -------------------------------------------------------

    def build(self, model: LinearModel, x0: int = 0) -> None:
        """Add the columns and rows to ``model`` (``x`` at ``x0``)."""
        inst, ob = self.instance, self.instance.onboard
        assert ob is not None
        c = inst.collects
        sat_of = inst.collect_satellite[self.ls.idx]
        d = ob.downlinks
        for s, res in enumerate(ob.resources):
            coll = np.flatnonzero(sat_of == s).astype(np.int64)
            coll = coll[np.argsort(c.start[self.ls.idx[coll]],
                                   kind="stable")]
            dl = (np.flatnonzero(d.satellite == s).astype(np.int64)
                  if _stores(res) else np.zeros(0, np.int64))
            powered = res.models_power and self.with_battery
            if not _stores(res) and not powered:
                continue
            self.sats.append(_Satellite(s, res, coll, dl))
        for sat in self.sats:
            sat.y = model.add_columns(f"downlink_s{sat.s}", sat.dl.size,
                                      0.0, 1.0, integer=True)
            self.num_downlinks += sat.dl.size
            self._conflicts(model, x0, sat)
            if _stores(sat.res):
                self._storage(model, x0, sat)
            if sat.res.models_power and self.with_battery:
                self._battery(model, x0, sat)

    def _acts(self, sat: _Satellite) -> tuple[NDArray, ...]:
        """The satellite's candidate activities, downlinks first:
        start, end, los_start, los_end, and whether each is a downlink."""
        c, d = self.instance.collects, self.onboard.downlinks
        g = self.ls.idx[sat.coll]
        start = np.concatenate([d.start[sat.dl], c.start[g]])
        end = np.concatenate([d.end[sat.dl], c.end[g]])
        l0 = np.concatenate([d.los_start[sat.dl], c.los_start[g]])
        l1 = np.concatenate([d.los_end[sat.dl], c.los_end[g]])
        is_dl = np.arange(start.size) < sat.dl.size
        return start, end, l0.reshape(-1, 3), l1.reshape(-1, 3), is_dl

    def _cols(self, x0: int, sat: _Satellite) -> NDArray[np.int64]:
        """Model column of each activity of :meth:`_acts`."""
        return np.concatenate([sat.y + np.arange(sat.dl.size),
                               x0 + sat.coll]).astype(np.int64)

    def _conflicts(self, model: LinearModel, x0: int,
                   sat: _Satellite) -> None:
        """Clique rows over overlapping activities, pair rows over the
        other incompatible pairs, every one holding a downlink."""
        if sat.dl.size == 0:
            return
        start, end, l0, l1, is_dl = self._acts(sat)
        cols = self._cols(x0, sat)
        slew = self._slew_model(sat.s)
        order = np.argsort(start, kind="stable")
        st = start[order]
        longest = float((end - start).max())
        # cliques: the activities holding each downlink's start, and each
        # collect start inside a downlink
        dpts = start[is_dl]
        cpos = np.flatnonzero(~is_dl)
        inside = np.zeros(cpos.size, bool)
        for j in np.flatnonzero(is_dl):
            inside |= (start[cpos] >= start[j]) & (start[cpos] < end[j])
        pts = np.unique(np.concatenate([dpts, start[cpos[inside]]]))
        cliques: set[tuple[int, ...]] = set()
        for t in pts:
            lo = np.searchsorted(st, t - longest, side="left")
            hi = np.searchsorted(st, t, side="right")
            cand = order[lo:hi]
            mem = cand[(start[cand] <= t) & (end[cand] > t)]
            if mem.size > 1 and is_dl[mem].any():
                cliques.add(tuple(sorted(int(i) for i in mem)))
        # pairs (a first) that do not overlap yet cannot follow: b starts
        # in [end_a, end_a + horizon)
        h = slew.horizon
        lo = np.searchsorted(st, end, side="left")
        hi = np.searchsorted(st, end + h, side="left")
        aa = np.repeat(np.arange(start.size), hi - lo)
        bb = order[ranges(lo, hi - lo)]
        keep = (is_dl[aa] | is_dl[bb]) & (aa != bb)
        aa, bb = aa[keep], bb[keep]
        bad = ~_compatible(end[aa], l1[aa], start[bb], l0[bb], slew)
        a_list, b_list = aa[bad], bb[bad]
        rows, members = [], []
        for k, cl in enumerate(sorted(cliques)):
            rows += [k] * len(cl)
            members += list(cl)
        nc = len(cliques)
        p = a_list.size
        row = np.concatenate([np.asarray(rows, np.int64),
                              nc + np.repeat(np.arange(p), 2)])
        col = np.concatenate([np.asarray(members, np.int64),
                              np.stack([a_list, b_list], 1).reshape(-1)])
        model.add_rows(f"activity_conflict_s{sat.s}", nc + p, row,
                       cols[col.astype(np.int64)], 1.0, -np.inf, 1.0)
        self.num_conflict_rows += nc + p

    def _storage(self, model: LinearModel, x0: int, sat: _Satellite) -> None:
        """moved <= volume x y; one level column per event, in [0, cap]."""
        res = sat.res
        c, d = self.instance.collects, self.onboard.downlinks
        g = self.ls.idx[sat.coll]
        nd = sat.dl.size
        data = self._data(sat)
        # storage in units of the largest collect's data, not in bits: the
        # rows' coefficients near 1 (bits, 1e9 to 1e12, leave HiGHS badly
        # scaled and its presolve slow)
        sat.unit = float(data.max()) if data.size and data.max() > 0 \
            else max(float(res.storage_capacity or 0.0), 1.0)
        data = data / sat.unit
        vol = float(res.downlink_rate or 0.0) * (d.end[sat.dl]
                                                 - d.start[sat.dl]) / sat.unit
        sat.moved = model.add_columns(f"moved_s{sat.s}", nd, 0.0, vol)
        model.add_rows(f"moved_by_downlink_s{sat.s}", nd,
                       np.concatenate([np.arange(nd), np.arange(nd)]),
                       np.concatenate([sat.moved + np.arange(nd),
                                       sat.y + np.arange(nd)]),
                       np.concatenate([np.ones(nd), -vol]), -np.inf, 0.0)
        when = np.concatenate([d.end[sat.dl], c.start[g]])
        kind = np.concatenate([np.zeros(nd, np.int64),
                               np.ones(g.size, np.int64)])
        pos = np.concatenate([np.arange(nd), np.arange(g.size)])
        order = np.lexsort((pos, kind, when))  # a downlink first on a tie
        sat.ev_kind, sat.ev_pos = kind[order], pos[order]
        ne = order.size
        cap = float(res.storage_capacity or 0.0) / sat.unit
        sat.level = model.add_columns(f"storage_s{sat.s}", ne, 0.0, cap)
        k = np.arange(ne)
        # level_k - level_{k-1} - data x_c + moved_d = 0 (level_{-1}: the
        # initial storage, on the right-hand side)
        is_c = sat.ev_kind == 1
        act_col = np.where(is_c, x0 + sat.coll[np.where(is_c, sat.ev_pos, 0)],
                           sat.moved + np.where(is_c, 0, sat.ev_pos))
        act_val = np.where(is_c, -data[np.where(is_c, sat.ev_pos, 0)], 1.0)
        row = np.concatenate([k, k[1:], k])
        col = np.concatenate([sat.level + k, sat.level + k[:-1], act_col])
        val = np.concatenate([np.ones(ne), -np.ones(max(ne - 1, 0)),
                              act_val])
        rhs = np.zeros(ne)
        if ne:
            rhs[0] = float(res.initial_storage) / sat.unit
        model.add_rows(f"storage_balance_s{sat.s}", ne, row, col, val, rhs,
                       rhs)

    def _data(self, sat: _Satellite) -> NDArray[np.float64]:
        """Data of each of the satellite's collects, bit."""
        c = self.instance.collects
        g = self.ls.idx[sat.coll]
        res = sat.res
        if res.collect_data is not None:
            return np.full(g.size, float(res.collect_data))
        return float(res.payload_rate or 0.0) * (c.end[g] - c.start[g])

    def _battery(self, model: LinearModel, x0: int, sat: _Satellite) -> None:
        """Charge at every breakpoint, one balance row per segment."""
        res = sat.res
        ob = self.onboard
        horizon = float(self.instance.meta.horizon)
        start, end, l0, l1, is_dl = self._acts(sat)
        cols = self._cols(x0, sat)
        power = np.where(is_dl, res.downlink_power, res.imaging_power)
        idle = res.idle_power
        if res.slewing_power != idle and start.size:
            self.exact = False
        if self.relaxed:
            # outside the activities the load is at least the lesser
            idle = min(idle, res.slewing_power)
        extra_slew = 0.0 if self.relaxed else res.slewing_power - idle
        win_start = np.zeros(0)
        if extra_slew > 0 and start.size:
            win_start = np.maximum(
                start - self._longest_slew_in(sat, start, end, l0, l1), 0.0)
        e = ob.eclipses
        m = e.satellite == sat.s
        t = np.unique(np.clip(np.concatenate(
            [[0.0, horizon], start, end, win_start, e.start[m], e.end[m]]),
            0.0, horizon))
        sat.t = t
        length = np.diff(t)
        shadow = e.shadow_time(sat.s, t[:-1], t[1:])
        sat.idle = idle
        sat.base = res.solar_power * (length - shadow) - idle * length
        nseg = length.size
        cap = float(res.battery_capacity or 0.0)
        init = cap if res.initial_charge is None else float(res.initial_charge)
        lo = np.full(t.size, float(res.minimum_charge))
        hi = np.full(t.size, cap)
        lo[0] = hi[0] = sat.initial_charge = init
        sat.charge = model.add_columns(f"charge_s{sat.s}", t.size, lo, hi)
        # segments each activity covers: t[j] in [start, end)
        j0 = np.searchsorted(t, start, side="left")
        j1 = np.searchsorted(t, end, side="left")
        seg = ranges(j0, j1 - j0)
        who = np.repeat(np.arange(start.size), j1 - j0)
        coef = (power - idle)[who] * length[seg]
        nz = coef != 0
        sat.cov_seg, sat.cov_col = seg, cols[who]
        sat.cov_val = (power - idle)[who]
        k = np.arange(nseg)
        row = [k, k, seg[nz]]
        col = [sat.charge + k + 1, sat.charge + k, cols[who][nz]]
        val = [np.ones(nseg), -np.ones(nseg), coef[nz]]
        if extra_slew > 0 and start.size:
            sat.slewing = model.add_columns(f"slewing_s{sat.s}", nseg)
            row.append(k)
            col.append(sat.slewing + k)
            val.append(extra_slew * length)
            sat.act_cols = cols
            self._slew_windows(model, sat, start, end, win_start, cols)
        model.add_rows(f"battery_s{sat.s}", nseg, np.concatenate(row),
                       np.concatenate(col), np.concatenate(val), -np.inf,
                       sat.base)

    def _longest_slew_in(self, sat: _Satellite, start: NDArray,
                         end: NDArray, l0: NDArray, l1: NDArray
                         ) -> NDArray[np.float64]:
        """Per activity, its longest slew from an activity that may
        precede it (0 where none may)."""
        slew = self._slew_model(sat.s)
        out = np.zeros(start.size)
        for b in range(start.size):
            earlier = np.flatnonzero(end <= start[b])
            if earlier.size == 0:
                continue
            s_ab = slew.slew_time(l1[earlier], l0[b])
            ok = end[earlier] + s_ab <= start[b]
            if ok.any():
                out[b] = float(s_ab[ok].max())
        return out

    def _slew_windows(self, model: LinearModel, sat: _Satellite,
                      start: NDArray, end: NDArray, win_start: NDArray,
                      cols: NDArray) -> None:
        """Over each activity ``b``'s slew window: ``w_j >= x_b +
        earlier_b - 1 - sum_{c in S} x_c``, ``S`` the activities that
        start before ``b`` and end after ``t_j`` (``b``'s slew starts after
        segment ``j``); ``earlier_b`` says that some activity before ``b``
        is taken (the first one does not slew): ``earlier_i >= x_{i-1}``,
        ``earlier_i >= earlier_{i-1}`` in start order, 0 at the first."""
        t = sat.t
        n_act = start.size
        order = np.argsort(start, kind="stable")
        pos = np.empty(n_act, np.int64)
        pos[order] = np.arange(n_act)
        up = np.ones(n_act)
        up[0] = 0.0
        sat.earlier = model.add_columns(f"earlier_s{sat.s}", n_act, 0.0, up)
        m = max(n_act - 1, 0)
        k = np.arange(m)
        # earlier_{i+1} - x_{o_i} >= 0 and earlier_{i+1} - earlier_i >= 0
        model.add_rows(f"earlier_s{sat.s}", 2 * m,
                       np.concatenate([k, k, m + k, m + k]),
                       np.concatenate([sat.earlier + k + 1, cols[order[:-1]],
                                       sat.earlier + k + 1, sat.earlier + k]),
                       np.concatenate([np.ones(m), -np.ones(m), np.ones(m),
                                       -np.ones(m)]), 0.0, np.inf)
        sat.earlier_col = sat.earlier + pos
        j0 = np.searchsorted(t, win_start, side="left")
        j1 = np.searchsorted(t, start, side="left")
        cnt = np.maximum(j1 - j0, 0)
        wseg = ranges(j0, cnt)
        wact = np.repeat(np.arange(n_act), cnt)
        n = wseg.size
        # S: activities ending after t_j that start before b; they end
        # by b's start plus the longest activity (else they overlap b,
        # which the conflict rows forbid anyway)
        by_end = np.argsort(end, kind="stable")
        en = end[by_end]
        longest = float((end - start).max())
        lo = np.searchsorted(en, t[wseg], side="right")
        hi = np.searchsorted(en, start[wact] + longest, side="right")
        c1 = np.maximum(hi - lo, 0)
        r1 = np.repeat(np.arange(n), c1)
        m1 = by_end[ranges(lo, c1)]
        keep = (start[m1] < start[wact[r1]]) & (m1 != wact[r1])
        r1, m1 = r1[keep], m1[keep]
        sat.win_seg, sat.win_col = wseg, cols[wact]
        sat.win_earlier = sat.earlier_col[wact]
        sat.win_row = r1
        sat.win_member = cols[m1]
        row = np.concatenate([np.arange(n), np.arange(n), np.arange(n),
                              sat.win_row])
        col = np.concatenate([sat.slewing + wseg, sat.win_col,
                              sat.win_earlier, sat.win_member])
        val = np.concatenate([np.ones(n), -np.ones(n), -np.ones(n),
                              np.ones(sat.win_row.size)])
        model.add_rows(f"slewing_window_s{sat.s}", n, row, col, val, -1.0,
                       np.inf)

    # -- plans and vectors ------------------------------------------------

    def downlinks(self, values: NDArray[np.float64]) -> NDArray[np.int64]:
        """The downlinks a solution vector takes (``y > 1/2``), ascending."""
        out = [sat.dl[values[sat.y: sat.y + sat.dl.size] > 0.5]
               for sat in self.sats]
        return np.sort(np.concatenate([np.zeros(0, np.int64), *out]))

    def complete(self, plan: Plan, chosen: NDArray[np.int64],
                 v: NDArray[np.float64], x0: int = 0) -> None:
        """Set the resource columns of ``plan`` (its collects are the local
        ``chosen``, already set in ``v``) in place: y, the amounts moved
        (the scorer's ``min(stored, volume)``), the storage levels, the
        slewing indicators and the charge by the model's own dynamics."""
        taken = set(int(j) for j in plan.downlinks)
        for sat in self.sats:
            y = np.array([int(j) in taken for j in sat.dl], dtype=float)
            v[sat.y: sat.y + sat.dl.size] = y
            if sat.level >= 0:
                self._complete_storage(sat, v, x0)
            if sat.charge >= 0:
                self._complete_battery(sat, v)

    def _complete_storage(self, sat: _Satellite, v: NDArray,
                          x0: int) -> None:
        d = self.onboard.downlinks
        vol = float(sat.res.downlink_rate or 0.0) * (
            d.end[sat.dl] - d.start[sat.dl]) / sat.unit
        data = self._data(sat) / sat.unit
        stored = float(sat.res.initial_storage) / sat.unit
        for k, (kind, pos) in enumerate(zip(sat.ev_kind, sat.ev_pos,
                                            strict=True)):
            if kind == 1:
                stored += data[pos] * v[x0 + sat.coll[pos]]
            else:
                moved = min(stored, vol[pos] * v[sat.y + pos])
                v[sat.moved + pos] = moved
                stored -= moved
            v[sat.level + k] = stored

    def _complete_battery(self, sat: _Satellite, v: NDArray) -> None:
        nseg = sat.base.size
        net = sat.base.copy()
        np.add.at(net, sat.cov_seg, -sat.cov_val * np.diff(sat.t)[
            sat.cov_seg] * v[sat.cov_col])
        if sat.slewing >= 0:
            # earlier: some activity before each one (in start order)
            n_act = sat.earlier_col.size
            by_pos = np.empty(n_act)
            by_pos[sat.earlier_col - sat.earlier] = v[sat.act_cols]
            earlier = np.zeros(n_act)
            if n_act > 1:
                earlier[1:] = np.maximum.accumulate(by_pos)[:-1]
            v[sat.earlier: sat.earlier + n_act] = earlier
            started = np.bincount(sat.win_row, v[sat.win_member],
                                  minlength=sat.win_seg.size)
            w = np.zeros(nseg)
            np.maximum.at(w, sat.win_seg, v[sat.win_col]
                          + v[sat.win_earlier] - 1.0 - started)
            w = np.clip(w, 0.0, 1.0)
            v[sat.slewing: sat.slewing + nseg] = w
            net -= (sat.res.slewing_power - sat.idle) * np.diff(sat.t) * w
        cap = float(sat.res.battery_capacity or 0.0)
        q = sat.initial_charge
        v[sat.charge] = q
        for j in range(nseg):
            q = min(cap, q + net[j])
            v[sat.charge + j + 1] = q


def plan_fits(instance: Instance, plan: Plan) -> bool:
    """Whether ``plan`` (collects and downlinks) keeps the onboard rules
    (2, 3 and 5 of the specification, with the scorer's relative tolerance
    :data:`RTOL` on levels): the slew rule across each satellite's
    activities, planned storage within its capacity and the battery above
    its minimum over the day. Collect pairs are not checked (the scorer's
    transitions do that).

    The solver checks its MILP's plan with it before handing it on: a
    vector within the engine's tolerances can still miss a level by more
    than :data:`RTOL` once rounded to 0/1.
    """
    ob = instance.onboard
    if ob is None:
        return True
    from ...downlinks import Battery

    c, d = instance.collects, ob.downlinks
    sat_of = instance.collect_satellite
    horizon = float(instance.meta.horizon)
    for s, res in enumerate(ob.resources):
        cs = plan.collects[sat_of[plan.collects] == s]
        ds = plan.downlinks[d.satellite[plan.downlinks] == s]
        start = np.concatenate([c.start[cs], d.start[ds]])
        end = np.concatenate([c.end[cs], d.end[ds]])
        l0 = np.concatenate([c.los_start[cs], d.los_start[ds]]).reshape(-1, 3)
        l1 = np.concatenate([c.los_end[cs], d.los_end[ds]]).reshape(-1, 3)
        kind = np.concatenate([np.zeros(cs.size, int), np.ones(ds.size, int)])
        order = np.lexsort((kind, start))
        start, end, l0, l1, kind = (a[order] for a in (start, end, l0, l1,
                                                        kind))
        slew_s = np.zeros(start.size)
        if start.size > 1:
            model = instance.satellites.slew(s)  # type: ignore[union-attr]
            slew_s[:-1] = model.slew_time(l1[:-1], l0[1:])
            with_dl = (kind[:-1] == 1) | (kind[1:] == 1)
            if (with_dl & (end[:-1] + slew_s[:-1] > start[1:])).any():
                return False
        cap = res.storage_capacity
        if res.models_data and cap is not None:
            dur = end - start
            size = np.array([res.data_per_collect(float(x)) or 0.0
                             for x in dur]) * (kind == 0)
            vol = float(res.downlink_rate or 0.0) * dur
            when = np.where(kind == 0, start, end)
            stored = float(res.initial_storage)
            for i in np.argsort(when, kind="stable"):
                stored = (stored + size[i] if kind[i] == 0
                          else max(0.0, stored - vol[i]))
                if stored > cap + RTOL * max(1.0, cap):
                    return False
        if res.models_power:
            m = ob.eclipses.satellite == s
            bat = Battery(res, ob.eclipses.start[m], ob.eclipses.end[m])
            q = float(res.initial_charge if res.initial_charge is not None
                      else res.battery_capacity or 0.0)
            lows = []
            t = 0.0
            for i in range(start.size):
                turn = float(start[i]) - (float(slew_s[i - 1]) if i else 0.0)
                q, lo = bat.advance(q, t, turn, res.idle_power)
                lows.append(lo)
                q, lo = bat.advance(q, turn, float(start[i]),
                                    res.slewing_power)
                lows.append(lo)
                load = res.imaging_power if kind[i] == 0 else \
                    res.downlink_power
                q, lo = bat.advance(q, float(start[i]), float(end[i]), load)
                lows.append(lo)
                t = float(end[i])
            q, lo = bat.advance(q, t, horizon, res.idle_power)
            lows.append(lo)
            mn = float(res.minimum_charge)
            if min(lows) < mn - RTOL * max(1.0, mn):
                return False
    return True


def with_downlinks(plan: Plan, downlinks: NDArray[np.int64]) -> Plan:
    """``plan`` taking ``downlinks`` (ascending)."""
    return replace(plan, downlinks=np.asarray(downlinks, dtype=np.int64))
