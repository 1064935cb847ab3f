"""Studies built on the engine, the solvers and the scorer.

* :mod:`.spread`: window start-time spread against time (the paper's
  Figures 1-2).
* :mod:`.experiments`: solver x instance x seed grids, resumable.
* :mod:`.reproduce`: the paper's whole study (Tables 3-4, Figures 1-2).
* :mod:`.fleet`: the same study on a 4-satellite fleet.
* :mod:`.paper`: the paper's published numbers.
"""
