"""Trajectories on a fixed time grid, Earth-fixed, and their interpolation.

The orbit engine hands every later stage one :class:`Trajectories` object:
the nominal trajectory and the sampled ones, all on the same time grid, in
ITRF (ECEF), with the GCRF->ITRF rotation of each grid epoch so that
line-of-sight vectors can be turned into the inertial frame. Positions
between grid points come from cubic Hermite interpolation on position and
velocity (exact to a few mm at a 10 s grid in LEO).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["OMEGA_EARTH", "Trajectories"]

OMEGA_EARTH = 7.292115146706979e-5  # rad/s, IERS value used by brahe


@dataclass(frozen=True, eq=False)
class Trajectories:
    """S trajectories sampled on one time grid.

    Parameters
    ----------
    t
        ``(T,)`` grid, s since epoch, increasing, uniform step.
    r
        ``(S, T, 3)`` ECEF (ITRF) positions, m.
    v
        ``(S, T, 3)`` ECEF velocities (Earth-fixed frame derivative), m/s.
    eci_to_ecef
        ``(T, 3, 3)`` GCRF->ITRF rotation at each grid epoch.
    epoch
        ISO-8601 UTC epoch of ``t = 0``.
    """

    t: NDArray[np.float64]
    r: NDArray[np.float64]
    v: NDArray[np.float64]
    eci_to_ecef: NDArray[np.float64]
    epoch: str

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=np.float64)
        r = np.asarray(self.r, dtype=np.float64)
        v = np.asarray(self.v, dtype=np.float64)
        rot = np.asarray(self.eci_to_ecef, dtype=np.float64)
        if r.ndim == 2:
            r, v = r[None], v[None]
        if t.ndim != 1 or t.size < 2 or (np.diff(t) <= 0).any():
            raise ValueError("t must be an increasing grid of >= 2 epochs")
        if r.shape != (r.shape[0], t.size, 3) or v.shape != r.shape:
            raise ValueError(f"r and v must be (S, {t.size}, 3)")
        if rot.shape != (t.size, 3, 3):
            raise ValueError(f"eci_to_ecef must be ({t.size}, 3, 3)")
        for name, arr in (("t", t), ("r", r), ("v", v), ("eci_to_ecef", rot)):
            object.__setattr__(self, name, arr)

    @property
    def num_trajectories(self) -> int:
        return int(self.r.shape[0])

    @property
    def step(self) -> float:
        return float(self.t[1] - self.t[0])

    def subset(self, idx: ArrayLike) -> Trajectories:
        """The trajectories ``idx`` (an index or slice over S)."""
        sel = np.atleast_1d(np.arange(self.num_trajectories)[idx])
        return Trajectories(
            self.t, self.r[sel], self.v[sel], self.eci_to_ecef, self.epoch
        )

    def _locate(self, times: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        times = np.asarray(times, dtype=np.float64)
        if times.size and (
            times.min() < self.t[0] - 1e-9 or times.max() > self.t[-1] + 1e-9
        ):
            raise ValueError("times outside the trajectory grid")
        i = np.clip(
            np.searchsorted(self.t, times, side="right") - 1,
            0,
            self.t.size - 2,
        )
        h = self.t[i + 1] - self.t[i]
        s = (times - self.t[i]) / h
        return i, s, h

    def state_at(
        self, traj: ArrayLike, times: ArrayLike
    ) -> tuple[NDArray, NDArray]:
        """ECEF position and velocity by cubic Hermite interpolation.

        Parameters
        ----------
        traj
            Trajectory index per query (broadcast with ``times``).
        times
            Query times, s since epoch, inside the grid.

        Returns
        -------
        r, v
            ``(..., 3)`` position (m) and velocity (m/s).
        """
        traj, times = np.broadcast_arrays(
            np.asarray(traj, dtype=np.int64), np.asarray(times, dtype=float)
        )
        i, s, h = self._locate(times)
        p0, p1 = self.r[traj, i], self.r[traj, i + 1]
        m0, m1 = self.v[traj, i] * h[..., None], self.v[traj, i + 1] * h[
            ..., None
        ]
        s = s[..., None]
        s2, s3 = s * s, s * s * s
        pos = (
            (2 * s3 - 3 * s2 + 1) * p0
            + (s3 - 2 * s2 + s) * m0
            + (-2 * s3 + 3 * s2) * p1
            + (s3 - s2) * m1
        )
        dpos = (
            (6 * s2 - 6 * s) * p0
            + (3 * s2 - 4 * s + 1) * m0
            + (-6 * s2 + 6 * s) * p1
            + (3 * s2 - 2 * s) * m1
        ) / h[..., None]
        return pos, dpos

    def nadir_rate(self, which: int) -> float:
        """Fastest rotation of the geocentric nadir in inertial space, deg/s.

        The nadir ``-r / |r|`` turns at ``|r x v_inertial| / |r|^2``, where
        ``v_inertial = v + omega x r`` (the magnitude is the same in every
        frame). Taken at the grid nodes of trajectory ``which``: on a near
        circular orbit it changes by parts in 10^5 over a grid step, far
        below the margin callers add (see
        :func:`tasking_opt.engine.agility.certified_horizon`).
        """
        r, v = self.r[which], self.v[which]
        vi = v + np.cross(np.array([0.0, 0.0, OMEGA_EARTH]), r)
        rate = np.linalg.norm(np.cross(r, vi), axis=-1) / np.einsum(
            "ij,ij->i", r, r)
        return float(np.degrees(rate.max()))

    def ecef_to_eci(self, times: ArrayLike, vec: ArrayLike) -> NDArray:
        """Rotate ECEF direction vectors at ``times`` into GCRF.

        The Earth's spin is applied exactly from both neighbouring grid
        rotations, and the two results are blended linearly: what is left,
        precession, nutation and polar motion, changes almost linearly over
        a grid step (at a 10 s grid the blend is within 4e-11 rad of brahe,
        a one-sided estimate 1.5e-9 rad).
        """
        times = np.asarray(times, dtype=np.float64)
        i, s, h = self._locate(times)
        dt = s * h
        vec = np.asarray(vec, dtype=np.float64)

        def from_node(j: NDArray, lag: NDArray) -> NDArray:
            # R(t) = Rz(-w lag) R(t_j) for ECI->ECEF; invert:
            # v_eci = R(t_j)^T Rz(w lag) v
            c, sn = np.cos(OMEGA_EARTH * lag), np.sin(OMEGA_EARTH * lag)
            x = c * vec[..., 0] - sn * vec[..., 1]
            y = sn * vec[..., 0] + c * vec[..., 1]
            spun = np.stack([x, y, np.broadcast_to(vec[..., 2], x.shape)],
                            axis=-1)
            return np.einsum("...ji,...j->...i", self.eci_to_ecef[j], spun)

        w = s[..., None]
        return (1.0 - w) * from_node(i, dt) + w * from_node(i + 1, dt - h)
