"""SGP4 nominal trajectories of TLE orbits (brahe's ``SGPPropagator``).

A TLE is a mean-element fit for the SGP4 model: its SGP4 trajectory is the
orbit its producer meant, while the TLE's state fed to a numerical force
model drifts away from it by kilometres a day (docs/engine.md). With
``orbit.propagator = "sgp4"`` the nominal trajectory is the SGP4 one, and
each sampled trajectory is that nominal plus the force model's difference
between the sampled and the nominal initial state: SGP4 gives the mean
motion, the force model the growth of the errors.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ...exceptions import InvalidScenarioError
from ..scenario import Scenario
from .frames import brahe, grid_epochs, time_grid
from .propagate import to_trajectories
from .trajectory import Trajectories

__all__ = ["sgp4_states", "with_sgp4_nominal"]


def sgp4_states(scenario: Scenario) -> NDArray[np.float64]:
    """``(T, 6)`` GCRF SGP4 states of the scenario's TLE on its grid.

    brahe evaluates SGP4 at any epoch, before or after the TLE's own, so
    the grid may start anywhere. brahe's SGP4 uses the WGS84 constants
    (BRAHE.md section 6).
    """
    orb = scenario.orbit
    if orb.kind != "tle" or orb.tle is None:
        raise ValueError("sgp4_states needs a tle orbit")
    bh = brahe()
    try:
        sgp = bh.SGPPropagator.from_tle(orb.tle[0], orb.tle[1], 60.0)
    except (RuntimeError, ValueError) as exc:
        name = f"satellites[{scenario.satellite}]." if scenario.satellite \
            else ""
        raise InvalidScenarioError(
            f"{scenario.file or 'scenario'}: {name}orbit.tle: not a valid "
            f"TLE ({exc})") from None
    epochs = grid_epochs(orb.epoch, time_grid(scenario.horizon,
                                              scenario.grid_step))
    return np.asarray(sgp.states_gcrf(epochs), dtype=np.float64)


def with_sgp4_nominal(scenario: Scenario, traj: Trajectories
                      ) -> Trajectories:
    """``traj`` moved so that its trajectory 0 is the SGP4 nominal.

    Every trajectory gets the same offset, SGP4 nominal minus numerical
    nominal (ITRF states are linear in GCRF ones, so the offset may be
    taken in either frame): trajectory ``k`` keeps its exact difference to
    the numerical nominal.
    """
    sgp = to_trajectories(scenario, sgp4_states(scenario)[None],
                          traj.eci_to_ecef)
    dr = sgp.r[0] - traj.r[0]
    dv = sgp.v[0] - traj.v[0]
    return Trajectories(traj.t, traj.r + dr, traj.v + dv, traj.eci_to_ecef,
                        traj.epoch)
