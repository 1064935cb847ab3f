"""MILP planners: pairwise (the paper's baseline), clique and flow models.

The package reads top down: :mod:`.solver` (the registered solvers and
their option table) turns the options into :mod:`.options` objects and
runs one of :mod:`.methods` (direct, components, rolling horizon, LNS,
target moves, Lagrangian fixing); these build models from
:mod:`.formulations` and solve them with :mod:`.backends`.

Registered solvers:

* ``milp`` -- formulation ``strong`` (= ``clique``) | ``pairwise`` |
  ``flow``, objective ``nominal`` | ``expected`` | ``scenario``, front end
  ``highs`` (matrix straight to highspy) | ``pyomo`` | ``cvxpy``, method
  ``direct`` | ``rolling`` | ``lns`` | ``lagrangian-fixing`` (chosen by
  the day's size by default);
* ``milp-cvxpy`` -- the same with the cvxpy front end by default;
* ``milp-fixing`` -- the same with ``method="lagrangian-fixing"``.

>>> from tasking_opt.solvers import solve
>>> from tasking_opt.engine.synthetic import chain_instance
>>> res = solve(chain_instance(4), solver="milp", objective="nominal")
>>> res.status.value, res.objective
('optimal', 4.0)
"""

from __future__ import annotations

from .solver import MilpCvxpySolver, MilpFixingSolver, MilpSolver

__all__ = ["MilpCvxpySolver", "MilpFixingSolver", "MilpSolver"]
