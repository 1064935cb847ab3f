"""Backends that solve a :class:`~..formulations.model.LinearModel`.

* :mod:`.highs`: the matrix straight to highspy (the default).
* :mod:`.pyomo`: a Pyomo model solved by HiGHS through Pyomo.
* :mod:`.cvxpy`: a cvxpy problem (HiGHS backend), for cross-checks.
* :mod:`.select`: the one call that picks among them by name.
"""
