"""MILP planners: pairwise (the paper's baseline), clique and flow models.

Registered solvers:

* ``milp`` -- formulation ``strong`` (= ``clique``) | ``pairwise`` |
  ``flow``, objective ``nominal`` |
  ``expected`` | ``scenario``, front end ``highs`` (matrix straight to
  highspy) | ``pyomo`` | ``cvxpy``, method ``direct`` | ``rolling`` |
  ``lns`` for instances too big for one MILP (chosen by size by default);
* ``milp-cvxpy`` -- the same with the cvxpy front end by default.

>>> from tasking_opt.solvers import solve
>>> from tasking_opt.engine.synthetic import chain_instance
>>> res = solve(chain_instance(4), solver="milp", objective="nominal")
>>> res.status.value, res.objective
('optimal', 4.0)
"""

from __future__ import annotations

from .solver import MilpCvxpySolver, MilpSolver

__all__ = ["MilpCvxpySolver", "MilpSolver"]
