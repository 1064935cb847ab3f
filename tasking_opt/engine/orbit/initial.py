"""The nominal initial state and Monte Carlo samples of initial errors.

Planning and evaluation trajectories use independent random streams,
spawned from the scenario seed (:func:`scenario_streams`), so adding
evaluation trajectories never changes the planning ones and vice versa.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ...exceptions import InvalidScenarioError
from ..scenario import Scenario, Uncertainty
from .frames import brahe, epoch_of

__all__ = [
    "initial_state",
    "rtn_basis",
    "sample_deviations",
    "sample_initial_states",
    "scenario_streams",
]


def scenario_streams(
    seed: int,
) -> tuple[np.random.SeedSequence, np.random.SeedSequence,
           np.random.SeedSequence]:
    """Independent ``(planning, evaluation, targets)`` seed sequences."""
    plan, evaluation, targets = np.random.SeedSequence(seed).spawn(3)
    return plan, evaluation, targets


def initial_state(scenario: Scenario) -> NDArray[np.float64]:
    """Nominal GCRF state ``(6,)`` at the scenario epoch, m and m/s.

    Keplerian elements are osculating; a TLE is propagated with brahe's
    SGP4 (WGS84 constants) to the epoch and its GCRF state is used as the
    initial state of the numerical propagation.
    """
    bh = brahe()
    orb = scenario.orbit
    if orb.kind == "cartesian":
        return np.asarray(orb.state, dtype=np.float64)
    if orb.kind == "keplerian":
        return np.asarray(
            bh.state_koe_to_eci(np.asarray(orb.elements),
                                bh.AngleFormat.DEGREES),
            dtype=np.float64,
        )
    try:
        sgp = bh.SGPPropagator.from_tle(orb.tle[0], orb.tle[1], 60.0)
    except (RuntimeError, ValueError) as exc:
        raise InvalidScenarioError(
            f"{scenario.file or 'scenario'}: orbit.tle: not a valid TLE "
            f"({exc})"
        ) from None
    return np.asarray(sgp.state_gcrf(epoch_of(orb.epoch)), dtype=np.float64)


def rtn_basis(state: NDArray) -> NDArray[np.float64]:
    """``(..., 3, 3)`` rows R (radial), T (along-track), N (orbit normal)."""
    r, v = state[..., :3], state[..., 3:6]
    rh = r / np.linalg.norm(r, axis=-1, keepdims=True)
    n = np.cross(r, v)
    nh = n / np.linalg.norm(n, axis=-1, keepdims=True)
    th = np.cross(nh, rh)
    return np.stack([rh, th, nh], axis=-2)


def sample_deviations(
    unc: Uncertainty,
    nominal: NDArray,
    n: int,
    seed: np.random.SeedSequence | int,
) -> NDArray[np.float64]:
    """``(n, 6)`` GCRF initial errors drawn from the scenario's Gaussian.

    Independent axes with the per-axis sds of ``unc``; in the RTN frame the
    axes are those of the nominal state.
    """
    rng = np.random.default_rng(seed)
    z = rng.standard_normal((n, 6))
    dev = z * np.concatenate([unc.position_sigma, unc.velocity_sigma])
    if unc.frame == "rtn":
        basis = rtn_basis(np.asarray(nominal, dtype=np.float64))
        dev = np.concatenate([dev[:, :3] @ basis, dev[:, 3:] @ basis],
                             axis=1)
    return dev


def sample_initial_states(
    scenario: Scenario,
    n: int,
    seed_sequence: np.random.SeedSequence | int,
    nominal: NDArray | None = None,
) -> NDArray[np.float64]:
    """``(n, 6)`` sampled GCRF initial states: nominal plus Gaussian error.

    Parameters
    ----------
    scenario
        Gives the nominal orbit and the uncertainty.
    n
        Number of samples.
    seed_sequence
        The stream to draw from (see :func:`scenario_streams`).
    nominal
        The nominal state, if already computed.

    Examples
    --------
    >>> from tasking_opt.engine.scenario import default_scenario_path, load_scenario
    >>> s = load_scenario(default_scenario_path())
    >>> plan, _, _ = scenario_streams(s.seed)
    >>> sample_initial_states(s, 3, plan).shape
    (3, 6)
    """
    x0 = initial_state(scenario) if nominal is None else np.asarray(nominal)
    return x0[None, :] + sample_deviations(scenario.uncertainty, x0, n,
                                           seed_sequence)
