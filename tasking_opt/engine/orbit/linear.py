"""Linearised ensembles: one state-transition-matrix propagation, many
sampled initial errors.

The STM ``Phi(t, t0)`` of the nominal orbit maps an initial error ``dx0``
to the error at ``t``: ``dx(t) = Phi(t) dx0``. Adding ``dx`` to the nominal
state in Cartesian coordinates puts a sample with a large along-track drift
on the tangent line instead of the orbit arc (tens of km off after a day at
sigma = 1 km, see BRAHE.md section 3), so the deviation is read in the
nominal's radial / along-track / cross-track frame and placed on the arc:
along-track and cross-track offsets become angles about the Earth's centre,
the radial offset changes the radius (:func:`curvilinear`). Velocities are
the exact time derivative of that map, so Hermite interpolation between
grid points stays consistent with the positions.

The STM may be propagated with a lower gravity degree than the nominal
(``force_model.stm_gravity_degree``, 20 by default): it costs about ten times
a state propagation at full degree. The nominal arc itself keeps the full
model.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray
from tqdm.auto import tqdm

from ..scenario import Scenario
from .forces import force_config, parameters, propagation_config
from .frames import brahe, epoch_of, grid_rotations, time_grid
from .propagate import (
    orbit_bar,
    propagate_eci,
    propagate_to_end,
    to_trajectories,
)
from .trajectory import Trajectories

__all__ = ["curvilinear", "linear_ensemble", "transition_matrices"]

_CHUNK = 128  # samples mapped per numpy batch (bounds temporaries)


def transition_matrices(
    scenario: Scenario, x0: NDArray, *,
    tick: Callable[[float], Any] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """STM of the nominal at every grid time and the STM model's states.

    Parameters
    ----------
    scenario
        The scenario.
    x0
        ``(6,)`` nominal GCRF initial state.
    tick
        Called with the orbit seconds covered as the propagation goes
        (:func:`~.propagate.propagate_to_end`).

    Returns
    -------
    phi
        ``(T, 6, 6)`` ``Phi(t, t0)`` on the grid.
    states
        ``(T, 6)`` GCRF nominal states of the (lower-degree) STM model.
    """
    bh = brahe()
    fm = scenario.force
    t = time_grid(scenario.horizon, scenario.grid_step)
    e0 = epoch_of(scenario.orbit.epoch)
    epochs = [e0 + float(x) for x in t]
    prop = bh.NumericalOrbitPropagator(
        e0, np.asarray(x0, dtype=np.float64),
        propagation_config(fm, stm=True),
        force_config(fm, min(fm.stm_gravity_degree, fm.gravity_degree)),
        parameters(scenario.spacecraft),
    )
    propagate_to_end(prop, e0, scenario.horizon, fm, tick)
    phi = np.array([np.asarray(prop.stm_at(e)) for e in epochs])
    return phi, np.asarray(prop.states_eci(epochs), dtype=np.float64)


def curvilinear(
    nominal: NDArray, dx: NDArray
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Place linear deviations on the orbit arc.

    Parameters
    ----------
    nominal
        ``(T, 6)`` nominal GCRF states.
    dx
        ``(K, T, 6)`` linear deviations (GCRF, Cartesian).

    Returns
    -------
    r, v
        ``(K, T, 3)`` GCRF positions and velocities of the samples.
    """
    r, v = nominal[None, :, :3], nominal[None, :, 3:]
    rn = np.linalg.norm(r, axis=-1, keepdims=True)
    R = r / rn
    h = np.cross(r, v)
    N = h / np.linalg.norm(h, axis=-1, keepdims=True)
    T = np.cross(N, R)
    omega = h / rn**2  # angular velocity of the RTN frame (in-plane part)
    dr, dv = dx[..., :3], dx[..., 3:]

    def comp(a: NDArray, u: NDArray) -> NDArray:
        return (a * u).sum(-1, keepdims=True)

    d_r, d_t, d_n = comp(dr, R), comp(dr, T), comp(dr, N)
    # rates of the RTN components: inertial rate plus the frame's rotation
    rate = [comp(dv, u) + comp(dr, np.cross(omega, u)) for u in (R, T, N)]
    rn_dot = comp(v, R)
    phi, psi, rho = d_t / rn, d_n / rn, rn + d_r
    phi_dot = rate[1] / rn - d_t * rn_dot / rn**2
    psi_dot = rate[2] / rn - d_n * rn_dot / rn**2
    rho_dot = rn_dot + rate[0]
    cf, sf, cp, sp = np.cos(phi), np.sin(phi), np.cos(psi), np.sin(psi)
    in_plane = cf * R + sf * T
    u = cp * in_plane + sp * N
    du_phi = cp * (-sf * R + cf * T)
    du_psi = -sp * in_plane + cp * N
    u_dot = du_phi * phi_dot + du_psi * psi_dot + np.cross(omega, u)
    return rho * u, rho_dot * u + rho * u_dot


def linear_ensemble(
    scenario: Scenario,
    x0: NDArray,
    deviations: NDArray,
    *,
    nominal_eci: NDArray | None = None,
    rotations: NDArray | None = None,
    progress: bool = False,
) -> Trajectories:
    """Trajectories of ``x0 + deviations`` by the linearised map.

    Parameters
    ----------
    scenario
        The scenario.
    x0
        ``(6,)`` nominal GCRF initial state.
    deviations
        ``(K, 6)`` GCRF initial errors (e.g. from
        :func:`~.initial.sample_deviations`).
    nominal_eci
        ``(T, 6)`` full-model nominal on the grid, if already propagated.
    rotations
        Precomputed grid rotations.
    progress
        Progress bars on stderr: the STM propagation (orbit seconds) and
        the mapping of the samples.

    Returns
    -------
    Trajectories
        ``K`` trajectories, ITRF, on the scenario grid.
    """
    dev = np.atleast_2d(np.asarray(deviations, dtype=np.float64))
    fm = scenario.force
    with orbit_bar("STM", scenario.horizon, progress=progress) as tick:
        phi, stm_states = transition_matrices(scenario, x0, tick=tick)
    if nominal_eci is None:
        nominal_eci = (
            stm_states
            if fm.stm_gravity_degree >= fm.gravity_degree
            else propagate_eci(scenario, np.asarray(x0)[None])[0]
        )
    x = np.empty((dev.shape[0], phi.shape[0], 6))
    with tqdm(total=dev.shape[0], desc="linear map", unit="traj",
              disable=not progress, leave=False) as bar:
        for lo in range(0, dev.shape[0], _CHUNK):
            d = dev[lo:lo + _CHUNK]
            dx = np.einsum("tij,kj->kti", phi, d)
            r, v = curvilinear(nominal_eci, dx)
            x[lo:lo + _CHUNK, :, :3], x[lo:lo + _CHUNK, :, 3:] = r, v
            bar.update(d.shape[0])
    if rotations is None:
        rotations = grid_rotations(scenario.orbit.epoch, time_grid(
            scenario.horizon, scenario.grid_step))
    return to_trajectories(scenario, x, rotations)
