"""MILP formulations as a :class:`~.model.LinearModel` (matrix form).

* :mod:`.model`: the column/row blocks every backend reads.
* :mod:`.pairwise`: one row per conflicting pair (the paper's model).
* :mod:`.clique`: window-pair clique rows (the default, a tight LP).
* :mod:`.flow`: unit flow on the compact network (the tightest LP).
* :mod:`.objective`: nominal, expected and scenario objectives.
* :mod:`.conflicts`: the conflicting pairs themselves.
* :mod:`.build`: one call from (instance, formulation, objective) to a model.
"""
