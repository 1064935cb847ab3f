"""Orbit engine: brahe propagation to Earth-fixed grids, ensembles.

* :mod:`.frames`: offline, deterministic brahe setup (EOP), epochs, the
  time grid and its GCRF->ITRF rotations.
* :mod:`.forces`: the scenario's force model as brahe configuration.
* :mod:`.initial`: the nominal initial state and sampled initial errors.
* :mod:`.propagate`: many initial states in parallel (processes or Dask).
* :mod:`.linear`: the linearised (state transition matrix) ensemble.
* :mod:`.trajectory`: the :class:`Trajectories` hand-off format.
"""

from .trajectory import Trajectories as Trajectories

__all__ = ["Trajectories"]
