"""The MDP planners on a fleet, deciding in time order.

The state holds one cursor per satellite (its last committed collect, or
none) and the collected targets. At a decision epoch each satellite's
actions are those of the one-satellite MDP from its cursor (collects of its
block that may follow it within the horizon, idle gaps skipped as
:meth:`~.actions.ActionModel.root_actions` does); the epoch is the earliest
real start among them, and the root actions are every satellite's actions
starting within the horizon of it, in real time order (so "first maximum"
still means "earliest"). Below the root the search follows the action's
own satellite (the model's candidates are chain successors within the
horizon, which stay in one satellite's block). The committed action
advances its satellite's cursor.

One satellite never comes here: the planners keep their own loop.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from ..base import Timer
from .actions import ActionModel
from .forward import PACE_SLACK, ForwardSearch
from .mcts import Mcts
from .memory import MemorySearch

__all__ = ["FleetRoot", "plan_forward_fleet", "plan_mcts_fleet"]

_FORGET_EVERY = 64  # committed steps between cache clean-ups


class FleetRoot:
    """Root actions of a fleet's MDP decided in time order.

    Parameters
    ----------
    model
        The action model (chain clock).
    allowed
        ``allowed(collects) -> mask``: whether each collect may be an
        action of the committed state (target not collected; with backups
        the memory rule).
    from_cursor
        ``from_cursor(last) -> actions``: the one-satellite root actions
        after collect ``last``.
    """

    def __init__(self, model: ActionModel,
                 allowed: Callable[[NDArray[np.int64]], NDArray[np.bool_]],
                 from_cursor: Callable[[int], NDArray[np.int64]]) -> None:
        inst = model.instance
        self.model = model
        self.allowed = allowed
        self.from_cursor = from_cursor
        self.ptr = inst.satellite_collect_ptr
        self.sat = inst.collect_satellite
        self.real = inst.collects.start
        self.cursor = np.full(inst.num_satellites, -1, dtype=np.int64)

    def _own(self, s: int) -> NDArray[np.int64]:
        """Satellite ``s``'s actions, in time order."""
        lo, hi = int(self.ptr[s]), int(self.ptr[s + 1])
        c = int(self.cursor[s])
        if c >= 0:
            acts = self.from_cursor(c)
            # an idle-gap skip past the block's end reaches the next
            # satellite: those are not this satellite's actions
            return acts[(acts >= lo) & (acts < hi)]
        # before its first collect: from the first allowed one of its
        # block (chain order is time order within a block)
        blk = self.model.by_start[lo:hi]
        blk = blk[self.allowed(blk)]
        if blk.size == 0:
            return blk
        st = self.model.start
        return blk[st[blk] <= float(st[blk[0]]) + self.model.horizon]

    def actions(self) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """The root actions (real time order, ties by index) and each
        one's root time: the end of its satellite's cursor, or the
        earliest of its satellite's actions (model clock)."""
        own = [self._own(s) for s in range(self.cursor.size)]
        times = []
        for s, acts in enumerate(own):
            c = int(self.cursor[s])
            times.append(np.full(acts.size, float(self.model.end[c]) if c >= 0
                                 else float(self.model.start[acts].min())
                                 if acts.size else 0.0))
        acts = np.concatenate(own)
        t_root = np.concatenate(times)
        if acts.size == 0:
            return acts, t_root
        real = self.real[acts]
        keep = real <= float(real.min()) + self.model.horizon
        acts, t_root, real = acts[keep], t_root[keep], real[keep]
        order = np.lexsort((acts, real))
        return acts[order], t_root[order]

    def advance(self, a: int) -> None:
        """Commit ``a``: its satellite's cursor."""
        self.cursor[int(self.sat[a])] = a

    def forget(self) -> None:
        """Drop cached candidate lists no cursor can return to: those of
        collects before the earliest cursor (model clock)."""
        live = self.cursor[self.cursor >= 0]
        if live.size:
            self.model.forget_before(float(self.model.start[live].min()))


def _pace(model: ActionModel) -> Callable[[int], float]:
    """Share of the day (real time) a plan ending with ``a`` has done."""
    real_s = model.instance.collects.start
    real_e = model.instance.collects.end
    t0 = float(real_s.min()) if real_s.size else 0.0
    span = max(float(real_e.max()) - t0, 1e-9) if real_s.size else 1.0
    return lambda a: (float(real_s[a]) - t0) / span if a >= 0 else 0.0


def plan_forward_fleet(fs: ForwardSearch, timer: Timer | None = None
                       ) -> tuple[list[int], bool]:
    """:meth:`~.forward.ForwardSearch.plan` (or the memory search's) in
    time order across a fleet: decision order, each satellite's collects
    in time order; False if a step fell back to depth 1 to keep pace."""
    model = fs.model
    inst = model.instance
    mem = fs if isinstance(fs, MemorySearch) else None
    taken = np.zeros(inst.num_targets, dtype=bool)
    if mem is not None:
        mem.reset()
        root = FleetRoot(model, mem._root_ok, mem.root_actions)
    else:
        root = FleetRoot(model, lambda x: ~taken[fs.target[x]],
                         lambda c: model.root_actions(c, taken))
        greedy = ForwardSearch(model, 1, fs.discount, fs.semi_markov,
                               value=fs.value, probability=fs.probability)
    paced = (timer is not None and np.isfinite(timer.limit)
             and fs.depth > 1 and inst.num_collects > 0)
    done = _pace(model)
    out: list[int] = []
    step_s = 0.0
    while True:
        acts, t_root = root.actions()
        if acts.size == 0:
            return out, fs.fallback_steps == 0
        shallow = False
        if paced:
            assert timer is not None
            shallow = (timer.elapsed / timer.limit
                       > done(out[-1] if out else -1) + PACE_SLACK
                       or timer.remaining < step_s)
        t_step = timer.elapsed if paced and timer is not None else 0.0
        if mem is not None and shallow:
            a = int(acts[int(np.argmax(mem.root_gain(acts)))])
        elif mem is not None:
            a, _ = mem.best_action_memory(-1, acts, t_root)
        else:
            a, _ = (greedy if shallow else fs).best_action(
                -1, acts, taken, t_root)
        if shallow:
            fs.fallback_steps += 1
        elif paced and timer is not None:
            step_s = max(step_s, timer.elapsed - t_step)
        out.append(a)
        if mem is not None:
            mem.commit(a)
        taken[fs.target[a]] = True
        root.advance(a)
        if len(out) % _FORGET_EVERY == 0:
            root.forget()


def plan_mcts_fleet(
    mc: Mcts, timer: Timer | None = None,
    reserve: Callable[[list[int]], float] | None = None,
) -> tuple[list[int], bool]:
    """:meth:`~.mcts.Mcts.plan` in time order across a fleet: decision
    order; False if the clock stopped the run."""
    model = mc.model
    taken = np.zeros(model.instance.num_targets, dtype=bool)
    mem = mc.memory
    if mem is not None:
        mem.reset()
        root = FleetRoot(model, mem._root_ok, mem.root_actions)
    else:
        root = FleetRoot(model, lambda x: ~taken[mc.target[x]],
                         lambda c: model.root_actions(c, taken))
    out: list[int] = []
    while True:
        clock = (timer if timer is None or reserve is None
                 else timer.held_back(reserve(out)))
        if clock is not None and clock.expired():
            return out, False
        acts, t_root = root.actions()
        a = mc.best_action(-1, acts, taken, clock, t_root)
        if a == -2:
            return out, False
        if a < 0:
            return out, True
        if (timer is not None and reserve is not None
                and timer.remaining < reserve([*out, a])):
            return out, False
        out.append(a)
        taken[mc.target[a]] = True
        if mem is not None:
            mem.commit(a)
        root.advance(a)
        if len(out) % _FORGET_EVERY == 0:
            root.forget()
