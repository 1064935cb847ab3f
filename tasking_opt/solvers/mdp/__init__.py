"""MDP planners: the paper's forward search, and Monte Carlo tree search.

Registered as ``mdp`` (:mod:`.forward`) and ``mcts`` (:mod:`.mcts`). Both
plan on the tasking MDP of Eddy & Kochenderfer -- state = last collect and
collected targets, actions = collects that may follow within a look-ahead
horizon, success with probability p(collect), reward on success -- and
commit one action at a time, stepping as if it succeeded. On a fleet
(``fleet_order="time"``, the default) they decide in time order across the
satellites (:mod:`.fleet`); ``fleet_order="chain"`` walks the chain,
satellite 0's day first. One satellite takes the same path either way.

On an instance with onboard resources (``instance.onboard``) both carry
each satellite's storage and charge in the state and offer its downlink
slots as actions (:mod:`.resources`, :mod:`.resource_search`): the plan is
feasible by construction and keeps its downlinks (no greedy repair).
Without onboard resources the search is the paper's MDP, unchanged.
"""

from __future__ import annotations

import math
import time

import numpy as np
from numpy.typing import NDArray

from ...exceptions import SolverError
from ...instance import Instance
from ...plan import Plan
from ..base import (
    BACKUP_OPTIONS,
    FLOOR_GRACE_S,
    Option,
    Result,
    SolutionStatus,
    SolveParams,
    SolverBase,
    Termination,
    Timer,
    collect_weights,
    make_result,
    max_collects_of,
    register,
)
from ..heuristics.fleet_order import FLEET_ORDERS, chain_ordered
from ..heuristics.greedy import (
    completion_in_time,
    fleet_completion_in_time,
    fleet_completion_order,
    greedy_completion,
)
from .actions import ActionModel
from .fleet import plan_forward_fleet, plan_mcts_fleet
from .forward import PACE_SLACK, ForwardSearch
from .mcts import Mcts
from .memory import MemorySearch, ScenarioBits, scenario_value
from .resource_search import ResourceForward, ResourceMcts
from .resources import DOWNLINK_VALUES, ResourceModel

__all__ = ["PAPER_HORIZON", "ActionModel", "ForwardSearch", "GreedyFloor",
           "Mcts", "MctsSolver", "MdpSolver", "MemorySearch",
           "ResourceForward", "ResourceMcts", "ResourceModel"]

#: The look-ahead of the paper's action generation, s: its
#: ``mdp_forward_search`` builds the actions with ``horizon=7200.0``
#: whatever horizon it is given.
PAPER_HORIZON = 7200.0


def _common_options() -> dict[str, Option]:
    return {
        "horizon": Option(float, 120.0, "look-ahead: actions start at most "
                          "this long after the last collect ends, s",
                          check=lambda v: v >= 0 and np.isfinite(v),
                          check_msg="must be a finite number >= 0 s"),
        "discount": Option(float, 0.95, "discount gamma in (0, 1]: per "
                           "decision, or per second if semi_markov",
                           check=lambda v: 0 < v <= 1,
                           check_msg="must be in (0, 1]"),
        "semi_markov": Option(bool, False, "discount by elapsed time, "
                              "gamma ** dt"),
        "fleet_order": Option(str, "time", "fleet decisions: time (in time "
                              "order across the satellites) | chain "
                              "(satellite 0's day first)",
                              choices=FLEET_ORDERS),
        "downlink_value": Option(str, "price", "with onboard resources: "
                                 "worth of a downlink, price (a price per "
                                 "bit freed) | shadow (that price by how "
                                 "full the storage is) | zero",
                                 choices=DOWNLINK_VALUES),
    }


def _plans_resources(instance: Instance, params: SolveParams) -> bool:
    """Whether the run plans the resources itself: an instance with
    onboard resources, one collect per target (the search with backups and
    the paper's state-value rule plan collects only, and get the greedy
    downlink repair)."""
    return (instance.onboard is not None and max_collects_of(params) == 1
            and params.options.get("value", "action") == "action")


def _resource_result(name: str, instance: Instance, root, finished: bool,
                     timer: Timer, params: SolveParams,
                     details: dict[str, object]) -> Result:
    """The Result of a resource-aware MDP run: its collects (in chain
    order) and downlinks, feasible by construction."""
    plan = Plan(chain_ordered(instance, root.collects()),
                downlinks=root.downlinks())
    return make_result(
        name, instance, plan, objective_kind="expected",
        termination=(Termination.HEURISTIC if finished
                     else Termination.TIME_LIMIT),
        status=SolutionStatus.FEASIBLE, bound=None, runtime=timer.elapsed,
        params=params,
        details={**details, "resources_planned": True,
                 "downlinks": {"scheduled": int(root.downlinks().size),
                               "collects_dropped": 0}},
        resources_planned=True)


def _time_order(instance: Instance, params: SolveParams) -> bool:
    """Whether the run decides in time order across a fleet (one
    satellite keeps its chain root, bit for bit)."""
    return (params.options["fleet_order"] == "time"
            and instance.num_satellites > 1)


#: Factor on the estimated time of a greedy completion that a search
#: leaves on its clock: the estimate scales one timed pass on a shared
#: machine.
RESERVE_MARGIN = 1.25


class GreedyFloor:
    """The ``probability`` greedy plan of a day, made before a search that
    a finite time limit may cut, and the time that pass took.

    A cut run completes its plan by the greedy rule and returns the greedy
    plan instead where that is better. Made after the search, the two
    greedy passes (about 1 s each on a 66,155-collect day under load) ran
    past a 2 s limit; made first, the pass is done and timed, and the
    search can stop in time for the completion (:meth:`completion_s`).

    Parameters
    ----------
    instance
        The day.
    model
        The search's action model (its clock: collect starts and ends).
    time_order
        A fleet decided in time order: the greedy plan in time order too,
        its collects in decision order (which a search's prefix follows),
        its clock the real one.
    deadline
        A :func:`time.monotonic` value: past it the pass stops, and the
        floor is the start of the day's greedy plan (``cut``).
    """

    def __init__(self, instance: Instance, model: ActionModel,
                 time_order: bool = False,
                 deadline: float | None = None) -> None:
        t0 = time.perf_counter()
        self.time_order = time_order
        if time_order:
            chosen, self.cut = fleet_completion_in_time(
                instance, [], deadline=deadline)
            self.collects: NDArray[np.int64] = np.asarray(chosen,
                                                          dtype=np.int64)
        else:
            plan, self.cut = completion_in_time(
                instance, [], fleet_order="chain", deadline=deadline)
            self.collects = plan.collects
        self.seconds = time.perf_counter() - t0
        self.instance = instance
        c = instance.collects
        self._end = c.end if time_order else model.end
        self._starts = np.sort((c.start if time_order else model.start)[
            self.collects])

    def _starts_greedy(self, prefix: list[int]) -> bool:
        """Whether ``prefix`` is the start of the greedy plan, whose
        completion is the greedy plan (greedy's next step depends only on
        the last collect and the targets taken)."""
        return self.collects[:len(prefix)].tolist() == prefix

    def completion_s(self, prefix: list[int]) -> float:
        """Estimated seconds to complete ``prefix`` by the greedy rule:
        none where it is the start of the greedy plan, else the timed pass
        scaled by the share of its collects that start after ``prefix``
        ends, times :data:`RESERVE_MARGIN`."""
        n = self._starts.size
        if n == 0 or self._starts_greedy(prefix):
            return 0.0
        t = float(self._end[prefix[-1]])
        left = n - int(np.searchsorted(self._starts, t, side="left"))
        return RESERVE_MARGIN * self.seconds * left / n

    def complete(self, prefix: list[int],
                 deadline: float | None = None) -> list[int]:
        """``prefix`` completed by the greedy rule (the greedy plan, not
        made again, where ``prefix`` is its start), as far as it gets by
        ``deadline`` (a :func:`time.monotonic` value)."""
        if self._starts_greedy(prefix):
            return self.collects.tolist()
        if self.time_order:
            return fleet_completion_order(self.instance, prefix,
                                          deadline=deadline)
        return greedy_completion(self.instance, prefix, fleet_order="chain",
                                 deadline=deadline).collects.tolist()

    def search_s(self) -> float:
        """Estimated seconds of a search of the whole day at depth 1 (one
        step per collect of the plan, as a greedy pass):
        :data:`RESERVE_MARGIN` times the timed pass. A search given less
        time could not cover the day."""
        return RESERVE_MARGIN * self.seconds


def _floor_first(instance: Instance, model: ActionModel,
                 timer: Timer, time_order: bool = False
                 ) -> GreedyFloor | None:
    """The greedy floor, made now where the limit is finite (a run without
    a limit is never cut and never needs it), until
    :data:`~..base.FLOOR_GRACE_S` past the limit at the latest."""
    return (GreedyFloor(instance, model, time_order,
                        timer.deadline(FLOOR_GRACE_S))
            if math.isfinite(timer.limit) else None)


def _search_clock(timer: Timer, floor: GreedyFloor | None) -> Timer | None:
    """The clock of a forward search that paces itself (from now), or
    None where the time the floor left cannot pay for a search.

    A paced search falls back to depth 1 when it runs behind the day, and
    its steps at depth 1 after its clock expires cover at most
    :data:`~.forward.PACE_SLACK` of the day: the clock is held back by that
    share of a depth-1 search (:meth:`GreedyFloor.search_s`), so that the
    whole run ends within the limit. A search that could not cover the
    day at depth 1 in the time left (plus :data:`~..base.FLOOR_GRACE_S`,
    as the floor: a small day's search at depth 1 takes milliseconds) is
    not started; the floor is the plan."""
    if floor is None:
        return timer
    if floor.cut or timer.remaining + FLOOR_GRACE_S < floor.search_s():
        return None
    return Timer(max(timer.remaining - PACE_SLACK * floor.search_s(),
                     1e-9))


def _day_result(
    name: str, instance: Instance, plan: list[int], finished: bool,
    timer: Timer, params: SolveParams, details: dict[str, object],
    floor: GreedyFloor | None = None,
) -> Result:
    """The Result of an MDP policy run over the day: a heuristic plan,
    marked as stopped by the time limit where the run was cut short.

    A cut run returns the greedy plan (``floor``'s, else made here)
    instead where that is better: a search cut on a dense day may have
    taken most of its steps at depth 1 or (MCTS) committed only part of
    the day. With backups (``max_collects_per_target > 1``) the plan is
    judged by the scenario objective, which counts a target once per
    scenario."""
    collects = np.asarray(plan, dtype=np.int64)
    backups = max_collects_of(params) > 1
    if not finished:
        greedy = (floor.collects if floor is not None
                  else greedy_completion(
                      instance, [],
                      fleet_order=params.options["fleet_order"]).collects)
        if backups:
            bits = ScenarioBits(instance.feasible)
            args = (bits, instance.collect_reward,
                    instance.collects.target.astype(np.int64),
                    instance.num_targets)
            used = scenario_value(*args, greedy) > scenario_value(
                *args, collects)
        else:
            w = collect_weights(instance, "expected")
            used = float(w[greedy].sum()) > float(w[collects].sum())
        collects = greedy if used else collects
        details = {**details, "greedy_floor": used}
    # a fleet decided in time order interleaves its satellites: the plan
    # is their chain (a chain-order plan is already one)
    return make_result(
        name, instance, Plan(chain_ordered(instance, collects)),
        objective_kind="scenario" if backups else "expected",
        termination=(Termination.HEURISTIC if finished
                     else Termination.TIME_LIMIT),
        status=SolutionStatus.FEASIBLE, bound=None,
        runtime=timer.elapsed, params=params, details=details)


@register
class MdpSolver(SolverBase):
    """The paper's MDP solved by forward search of depth d."""

    name = "mdp"
    description = (
        "MDP forward search (the paper's planner): depth-d look-ahead "
        "over collects within a horizon, success probability p"
    )
    warm_up = True  # paced by its clock: compile before it starts
    options = {
        "depth": Option(int, 3, "search depth, 1..4",
                        check=lambda v: 1 <= v <= 4,
                        check_msg="must be between 1 and 4"),
        "breadth": Option(int, 0, "actions kept per state below the root, "
                          "largest p x reward first (0: all)",
                          check=lambda v: v >= 0, check_msg="must be >= 0"),
        "actions": Option(str, "horizon", "action generation: horizon "
                          "(collects within `horizon`) | paper (within "
                          "7200 s, the paper's code)",
                          choices=("horizon", "paper")),
        "value": Option(str, "action", "value rule: action (p x reward of "
                        "the action) | state (the paper's code: reward of "
                        "the collected targets minus the others)",
                        choices=("action", "state")),
        "probability": Option(str, "planning", "success probability: "
                              "planning (share of planning scenarios) | "
                              "one (p = 1, the paper's code)",
                              choices=("planning", "one")),
        **_common_options(),
        **BACKUP_OPTIONS,
    }

    def solve(self, instance: Instance, params: SolveParams) -> Result:
        timer = Timer(params.time_limit)
        o = params.options
        horizon = PAPER_HORIZON if o["actions"] == "paper" else o["horizon"]
        if _plans_resources(instance, params):
            rm = ResourceModel(instance, horizon, o["downlink_value"],
                               o["probability"])
            rf = ResourceForward(rm, o["depth"], o["discount"],
                                 o["semi_markov"], o["breadth"])
            root = rf.plan(timer, o["fleet_order"] == "time")
            return _resource_result(
                self.name, instance, root, rf.fallback_steps == 0, timer,
                params, {"tree_states": rf.nodes,
                         "fallback_steps": rf.fallback_steps,
                         "fleet_order": o["fleet_order"]})
        model = ActionModel(instance, horizon)
        m = max_collects_of(params)
        if m > 1:
            if o["value"] != "action":
                raise SolverError(
                    "option 'value' of solver 'mdp' must be action with "
                    "max_collects_per_target > 1; got 'state'")
            feas = (instance.feasible if o["probability"] == "planning"
                    else np.ones_like(instance.feasible))
            fs: ForwardSearch = MemorySearch(
                model, o["depth"], o["discount"], o["semi_markov"], m,
                o["breadth"], feasible=feas)
        else:
            fs = ForwardSearch(model, o["depth"], o["discount"],
                               o["semi_markov"], o["breadth"],
                               value=o["value"],
                               probability=o["probability"])
        fleet = _time_order(instance, params)
        floor = _floor_first(instance, model, timer, fleet)
        # the search paces itself over the time the floor left (its own
        # clock from now: the pace compares the clock with the day done)
        clock = _search_clock(timer, floor)
        if clock is None:
            # no search: the floor is the plan
            plan: list[int] = []
            full = False
        else:
            plan, full = (plan_forward_fleet(fs, clock) if fleet
                          else fs.plan(clock))
        # the plan covers the day (but where the floor was cut); under a
        # binding time limit some steps were taken at depth 1 to keep pace
        return _day_result(
            self.name, instance, plan, full, timer, params,
            {"tree_states": fs.nodes, "fallback_steps": fs.fallback_steps,
             "capped_levels": fs.capped_levels,
             "fleet_order": o["fleet_order"],
             "searched": clock is not None}, floor)


@register
class MctsSolver(SolverBase):
    """The paper's MDP solved by Monte Carlo tree search (UCT)."""

    name = "mcts"
    description = (
        "MDP Monte Carlo tree search (UCT, sampled outcomes, greedy or "
        "random rollouts), one committed action at a time"
    )
    warm_up = True  # paced by its clock: compile before it starts
    options = {
        "iterations": Option(int, 64, "simulations per decision",
                             check=lambda v: v >= 1,
                             check_msg="must be >= 1"),
        "depth": Option(int, 6, "simulation depth (tree + rollout), "
                        "decisions", check=lambda v: v >= 1,
                        check_msg="must be >= 1"),
        "exploration": Option(float, 1.0, "UCB constant c, in units of "
                              "the largest reward",
                              check=lambda v: v >= 0 and np.isfinite(v),
                              check_msg="must be a finite number >= 0"),
        "rollout": Option(str, "greedy", "rollout policy: greedy | random",
                          choices=("greedy", "random")),
        **_common_options(),
        **BACKUP_OPTIONS,
    }

    def solve(self, instance: Instance, params: SolveParams) -> Result:
        timer = Timer(params.time_limit)
        o = params.options
        if _plans_resources(instance, params):
            rm = ResourceModel(instance, o["horizon"], o["downlink_value"])
            rmc = ResourceMcts(rm, iterations=o["iterations"],
                               depth=o["depth"],
                               exploration=o["exploration"],
                               rollout=o["rollout"], discount=o["discount"],
                               semi_markov=o["semi_markov"],
                               seed=params.seed)
            root = rmc.plan(timer, o["fleet_order"] == "time")
            return _resource_result(
                self.name, instance, root, rmc.fallback_steps == 0, timer,
                params, {"simulations": rmc.simulations,
                         "fallback_steps": rmc.fallback_steps,
                         "fleet_order": o["fleet_order"]})
        model = ActionModel(instance, o["horizon"])
        m = max_collects_of(params)
        # with backups the tree's rewards are scenario gains (no sampling)
        memory = (MemorySearch(model, 1, o["discount"], o["semi_markov"], m)
                  if m > 1 else None)
        mc = Mcts(model, iterations=o["iterations"], depth=o["depth"],
                  exploration=o["exploration"], rollout=o["rollout"],
                  discount=o["discount"], semi_markov=o["semi_markov"],
                  seed=params.seed, memory=memory)
        fleet = _time_order(instance, params)
        floor = _floor_first(instance, model, timer, fleet)
        # the search stops in time for the greedy completion of its plan
        reserve = None if floor is None else floor.completion_s
        searched = floor is None or not floor.cut
        if not searched:
            # no time left for a search: the floor is the plan
            assert floor is not None
            plan, finished = floor.collects.tolist(), False
        else:
            plan, finished = (plan_mcts_fleet(mc, timer, reserve) if fleet
                              else mc.plan(timer, reserve))
        if not finished:
            # the rest of the day by the greedy rule: cheap, where one
            # more decision of the search could take seconds (an
            # estimate: past the limit the completion stops, and the
            # floor is the plan where it is worth more)
            plan = (floor.complete(plan, timer.deadline(FLOOR_GRACE_S))
                    if floor is not None else
                    greedy_completion(
                        instance, plan,
                        fleet_order=o["fleet_order"]).collects.tolist())
        return _day_result(
            self.name, instance, plan, finished, timer, params,
            {"simulations": mc.simulations, "finished": finished,
             "fleet_order": o["fleet_order"], "searched": searched}, floor)
