"""MDP planners: the paper's forward search, and Monte Carlo tree search.

Registered as ``mdp`` (:mod:`.forward`) and ``mcts`` (:mod:`.mcts`). Both
plan on the tasking MDP of Eddy & Kochenderfer -- state = last collect and
collected targets, actions = collects that may follow within a look-ahead
horizon, success with probability p(collect), reward on success -- and
commit one action at a time, stepping as if it succeeded.
"""

from __future__ import annotations

import numpy as np

from ...exceptions import SolverError
from ...instance import Instance
from ...plan import Plan
from ..base import (
    BACKUP_OPTIONS,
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
from ..heuristics.greedy import at_least_greedy, greedy_completion
from .actions import ActionModel
from .forward import ForwardSearch
from .mcts import Mcts
from .memory import MemorySearch, ScenarioBits, scenario_value

__all__ = ["PAPER_HORIZON", "ActionModel", "ForwardSearch", "Mcts",
           "MctsSolver", "MdpSolver", "MemorySearch"]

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
    }


def _day_result(
    name: str, instance: Instance, plan: list[int], finished: bool,
    timer: Timer, params: SolveParams, details: dict[str, object],
) -> Result:
    """The Result of an MDP policy run over the day: a heuristic plan,
    marked as stopped by the time limit where the run was cut short.

    A cut run returns the greedy plan instead where that is better: a
    search cut on a dense day may have taken most of its steps at depth 1
    or (MCTS) committed only part of the day. With backups
    (``max_collects_per_target > 1``) the plan is judged by the scenario
    objective, which counts a target once per scenario."""
    collects = np.asarray(plan, dtype=np.int64)
    backups = max_collects_of(params) > 1
    if not finished:
        if backups:
            greedy = greedy_completion(instance, []).collects
            bits = ScenarioBits(instance.feasible)
            args = (bits, instance.collect_reward,
                    instance.collects.target.astype(np.int64),
                    instance.num_targets)
            used = scenario_value(*args, greedy) > scenario_value(
                *args, collects)
            collects = greedy if used else collects
        else:
            collects, used = at_least_greedy(
                instance, collects, collect_weights(instance, "expected"))
        details = {**details, "greedy_floor": used}
    return make_result(
        name, instance, Plan(collects),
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
        plan, full = fs.plan(timer)
        # the plan always covers the day; under a binding time limit some
        # steps were taken at depth 1 to keep pace
        return _day_result(
            self.name, instance, plan, full, timer, params,
            {"tree_states": fs.nodes, "fallback_steps": fs.fallback_steps,
             "capped_levels": fs.capped_levels})


@register
class MctsSolver(SolverBase):
    """The paper's MDP solved by Monte Carlo tree search (UCT)."""

    name = "mcts"
    description = (
        "MDP Monte Carlo tree search (UCT, sampled outcomes, greedy or "
        "random rollouts), one committed action at a time"
    )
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
        model = ActionModel(instance, o["horizon"])
        m = max_collects_of(params)
        # with backups the tree's rewards are scenario gains (no sampling)
        memory = (MemorySearch(model, 1, o["discount"], o["semi_markov"], m)
                  if m > 1 else None)
        mc = Mcts(model, iterations=o["iterations"], depth=o["depth"],
                  exploration=o["exploration"], rollout=o["rollout"],
                  discount=o["discount"], semi_markov=o["semi_markov"],
                  seed=params.seed, memory=memory)
        plan, finished = mc.plan(timer)
        if not finished:
            # the rest of the day by the greedy rule: cheap, where one
            # more decision of the search could take seconds
            plan = greedy_completion(instance, plan).collects.tolist()
        return _day_result(
            self.name, instance, plan, finished, timer, params,
            {"simulations": mc.simulations, "finished": finished})
