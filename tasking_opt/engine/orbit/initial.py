"""The nominal initial state and Monte Carlo samples of initial errors.

Planning and evaluation trajectories use independent random streams,
spawned from the scenario seed (:func:`scenario_streams`), so adding
evaluation trajectories never changes the planning ones and vice versa.
Each satellite of a fleet has its own pair (:func:`satellite_streams`):
satellite 0 draws exactly what a one-satellite scenario draws, and the
others draw independently of it and of each other.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...exceptions import InvalidScenarioError
from ..scenario import Scenario, Uncertainty
from .frames import brahe, epoch_of

__all__ = [
    "covariance_factor",
    "initial_state",
    "rtn_basis",
    "sample_deviations",
    "sample_initial_states",
    "satellite_streams",
    "scenario_streams",
]


def scenario_streams(
    seed: int,
) -> tuple[np.random.SeedSequence, np.random.SeedSequence,
           np.random.SeedSequence]:
    """Independent ``(planning, evaluation, targets)`` seed sequences."""
    plan, evaluation, targets = np.random.SeedSequence(seed).spawn(3)
    return plan, evaluation, targets


def satellite_streams(
    seed: int, index: int,
) -> tuple[np.random.SeedSequence, np.random.SeedSequence]:
    """Independent ``(planning, evaluation)`` streams of satellite
    ``index`` of a fleet.

    Satellite 0 takes the scenario's own streams (:func:`scenario_streams`),
    so a fleet's first satellite draws what the one-satellite scenario
    draws. Satellite ``i >= 1`` takes child ``2 + i`` of the seed's
    sequence (children 0-2 are the planning, evaluation and targets
    streams) and splits it in two: the draws of a satellite depend on the
    seed and its index only, not on the size of the fleet.

    Examples
    --------
    >>> p0, e0 = satellite_streams(0, 0)
    >>> p0.spawn_key == scenario_streams(0)[0].spawn_key
    True
    >>> satellite_streams(0, 2)[0].spawn_key
    (4, 0)
    """
    if index < 0:
        raise ValueError(f"satellite index must be >= 0, got {index}")
    if index == 0:
        plan, evaluation, _ = scenario_streams(seed)
        return plan, evaluation
    own = np.random.SeedSequence(seed, spawn_key=(2 + index,))
    plan, evaluation = own.spawn(2)
    return plan, evaluation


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
        sat = f"satellites[{scenario.satellite}]." if scenario.satellite \
            else ""
        raise InvalidScenarioError(
            f"{scenario.file or 'scenario'}: {sat}orbit.tle: not a valid "
            f"TLE ({exc})"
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

    Independent axes with the per-axis sds of ``unc``, or correlated ones
    by its covariance (:func:`covariance_factor`); in the RTN frame the
    axes are those of the nominal state.
    """
    rng = np.random.default_rng(seed)
    z = rng.standard_normal((n, 6))
    if unc.covariance is not None:
        dev = z @ covariance_factor(unc.covariance).T
    else:
        dev = z * np.concatenate([unc.position_sigma, unc.velocity_sigma])
    if unc.frame == "rtn":
        basis = rtn_basis(np.asarray(nominal, dtype=np.float64))
        dev = np.concatenate([dev[:, :3] @ basis, dev[:, 3:] @ basis],
                             axis=1)
    return dev


def covariance_factor(covariance: ArrayLike) -> NDArray[np.float64]:
    """``L`` with ``L L^T = C`` for a symmetric positive semi-definite ``C``.

    From the eigen-decomposition ``C = V diag(w) V^T`` as ``V diag(sqrt
    w)``, eigenvalues below zero (rounding of a singular matrix) set to 0:
    unlike a Cholesky factor it exists for a singular covariance, e.g. one
    with an exactly known velocity. ``z @ L.T`` for standard normal rows
    ``z`` has covariance ``C``.

    Examples
    --------
    >>> L = covariance_factor(np.diag([4.0, 0.0, 1.0]))
    >>> np.allclose(L @ L.T, np.diag([4.0, 0.0, 1.0]))
    True
    """
    c = np.asarray(covariance, dtype=np.float64)
    w, v = np.linalg.eigh((c + c.T) / 2.0)
    return v * np.sqrt(np.clip(w, 0.0, None))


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
