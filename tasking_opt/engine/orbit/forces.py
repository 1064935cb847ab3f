"""The scenario's force model and integrator as brahe configuration.

brahe's presets (``ForceModelConfig.default()`` etc.) use the DE440s
ephemeris, which is not in the wheel and would be downloaded, so the
paper's Table 1 model is assembled term by term: EGM2008 spherical
harmonics, Harris-Priester drag (cannon-ball), solar radiation pressure
(flat plate, conical eclipse), Sun and Moon from analytic low-precision
ephemerides, and the post-Newtonian relativity term.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..scenario import ForceModel, Spacecraft
from .frames import brahe

__all__ = ["force_config", "parameters", "propagation_config"]


def parameters(sc: Spacecraft) -> NDArray[np.float64]:
    """brahe's parameter vector ``[mass, drag area, Cd, SRP area, Cr]``."""
    return np.array(
        [sc.mass, sc.drag_area, sc.drag_coefficient, sc.srp_area,
         sc.reflectivity],
        dtype=np.float64,
    )


def force_config(fm: ForceModel, degree: int | None = None) -> Any:
    """brahe ``ForceModelConfig`` of ``fm``.

    Parameters
    ----------
    fm
        The scenario's force model.
    degree
        Replace the gravity degree and order (capped at ``fm``'s order),
        e.g. for the cheaper state-transition-matrix propagation.
    """
    bh = brahe()
    deg = fm.gravity_degree if degree is None else degree
    order = min(fm.gravity_order, deg)
    pi = bh.ParameterSource.parameter_index
    lp = bh.EphemerisSource.LowPrecision
    gravity = (
        bh.GravityConfiguration.spherical_harmonic(
            deg, order, bh.GravityModelType.EGM2008_120
        )
        if deg >= 2
        else bh.GravityConfiguration.point_mass()
    )
    bodies = [
        bh.ThirdBodyConfiguration(body, lp)
        for body, on in ((bh.ThirdBody.SUN, fm.sun),
                         (bh.ThirdBody.MOON, fm.moon))
        if on
    ]
    return bh.ForceModelConfig(
        gravity=gravity,
        drag=(
            bh.DragConfiguration(bh.AtmosphericModel.HARRIS_PRIESTER,
                                 pi(1), pi(2))
            if fm.drag else None
        ),
        srp=(
            bh.SolarRadiationPressureConfiguration(
                pi(3), pi(4), bh.EclipseModel.CONICAL
            )
            if fm.srp else None
        ),
        third_body=bodies or None,
        relativity=fm.relativity,
        mass=pi(0),
    )


def propagation_config(fm: ForceModel, *, stm: bool = False) -> Any:
    """brahe ``NumericalPropagationConfig``: RK4 with a fixed step, or DP54
    (adaptive, brahe's default tolerances) starting at ``fm.step``."""
    bh = brahe()
    if fm.integrator == "rk4":
        cfg = bh.NumericalPropagationConfig.with_method(
            bh.IntegrationMethod.RK4
        ).with_initial_step(fm.step)
    else:
        cfg = bh.NumericalPropagationConfig.default().with_initial_step(
            fm.step
        )
    if stm:
        cfg = cfg.with_stm().with_stm_history()
    return cfg
