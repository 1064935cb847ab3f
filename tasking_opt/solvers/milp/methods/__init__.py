"""Search strategies of the ``milp`` solver.

* :mod:`.direct`: one MILP over the day, after a Lagrangian bound.
* :mod:`.components`: one MILP per conflict component.
* :mod:`.day`: the state every decomposition shares.
* :mod:`.rolling`: rolling horizon over time blocks.
* :mod:`.lns`: large-neighbourhood search over time windows.
* :mod:`.target_moves`: neighbourhoods that move a target to another pass.
* :mod:`.fixing`: Lagrangian variable fixing, then an exact MILP.
"""
