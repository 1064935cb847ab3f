"""The nominal orbit of each satellite, sampled: what exports and maps need.

Planners never read it: feasibility lives in the windows, collects and the
transition structure. An operator's schedule gives each collect's off-nadir
angle, a map draws ground tracks and a Cesium viewer flies the satellites:
all three need the satellite's position at a given time, which the
instance otherwise does not hold. The engine stores the nominal trajectory
on a coarse grid (positions and velocities, Earth-fixed); between samples
a cubic Hermite spline, which matches position and velocity at both ends,
is good to metres at a 60 s spacing in low Earth orbit.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicHermiteSpline

from .exceptions import InvalidInstanceError

__all__ = ["WGS84_A", "WGS84_F", "Ephemeris", "ecef_of", "geodetic", "off_nadir"]

#: WGS84 semi-major axis, m, and flattening
WGS84_A = 6378137.0
WGS84_F = 1.0 / 298.257223563


def _fail(name: str, problem: str) -> None:
    raise InvalidInstanceError(f"ephemeris.{name}", problem)


@dataclass(frozen=True, eq=False)
class Ephemeris:
    """Sampled nominal positions and velocities of every satellite.

    Parameters
    ----------
    satellite
        ``(E,)`` int: satellite index of each sample; samples are grouped
        by satellite (nondecreasing).
    t
        ``(E,)`` s since the instance epoch, increasing within a satellite.
    position
        ``(E, 3)`` Earth-fixed (ITRF) position, m.
    velocity
        ``(E, 3)`` Earth-fixed velocity (the derivative of ``position``),
        m/s.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.array([0.0, 60.0])
    >>> r = np.array([[7e6, 0, 0], [7e6, 60 * 7.5e3, 0]])
    >>> v = np.array([[0, 7.5e3, 0], [0, 7.5e3, 0]])
    >>> eph = Ephemeris(np.zeros(2, np.int32), t, r, v)
    >>> eph.position_at(0, [30.0]).round().tolist()
    [[7000000.0, 225000.0, 0.0]]
    """

    satellite: NDArray[np.int32]
    t: NDArray[np.float64]
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]

    def __post_init__(self) -> None:
        sat = np.array(self.satellite, copy=True)
        if sat.ndim != 1 or (sat.size and sat.dtype.kind not in "iu"):
            _fail("satellite", "must be a 1-d integer array")
        sat = sat.astype(np.int32)
        n = sat.shape[0]
        t = np.array(self.t, dtype=np.float64, copy=True)
        if t.shape != (n,):
            _fail("t", f"must hold one time per sample ({n}), got {t.shape}")
        arrays = {"satellite": sat, "t": t}
        for name in ("position", "velocity"):
            arr = np.array(getattr(self, name), dtype=np.float64, copy=True)
            if arr.shape != (n, 3):
                _fail(name, f"must have shape ({n}, 3), got {arr.shape}")
            arrays[name] = arr
        for name in ("t", "position", "velocity"):
            if not np.isfinite(arrays[name]).all():
                _fail(name, "contains NaN or infinity")
        if n and sat.min() < 0:
            _fail("satellite", "indices must be >= 0")
        if n > 1 and (np.diff(sat) < 0).any():
            _fail("satellite", "samples must be grouped by satellite")
        same = np.diff(sat) == 0
        if n > 1 and (same & (np.diff(t) <= 0)).any():
            i = int(np.flatnonzero(same & (np.diff(t) <= 0))[0]) + 1
            _fail("t", f"must increase within a satellite (sample {i})")
        counts = np.bincount(sat) if n else np.zeros(0, np.int64)
        if (counts[counts > 0] < 2).any():
            _fail("t", "every satellite needs at least two samples")
        for name, arr in arrays.items():
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Ephemeris) and all(
            np.array_equal(getattr(self, f), getattr(other, f))
            for f in ("satellite", "t", "position", "velocity"))

    __hash__ = None  # type: ignore[assignment]

    @cached_property
    def _ptr(self) -> NDArray[np.int64]:
        s = int(self.satellite.max()) + 1 if len(self) else 0
        counts = np.bincount(self.satellite, minlength=s)
        return np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)

    def samples(self, satellite: int) -> slice:
        """The rows of one satellite."""
        if not self.covers(satellite):
            raise KeyError(f"the ephemeris has no samples of satellite "
                           f"{satellite}")
        ptr = self._ptr
        return slice(int(ptr[satellite]), int(ptr[satellite + 1]))

    def covers(self, satellite: int) -> bool:
        """Whether the ephemeris holds samples of ``satellite``."""
        ptr = self._ptr
        return bool(0 <= satellite < ptr.shape[0] - 1
                    and ptr[satellite] < ptr[satellite + 1])

    def position_at(self, satellite: int, t: ArrayLike) -> NDArray:
        """Earth-fixed position of ``satellite`` at times ``t``, m.

        Parameters
        ----------
        satellite
            Satellite index.
        t
            Times, s since epoch, within the satellite's samples.

        Returns
        -------
        numpy.ndarray
            ``(len(t), 3)`` positions (cubic Hermite between samples).

        Raises
        ------
        ValueError
            A time outside the sampled span.
        """
        rows = self.samples(satellite)
        ts = self.t[rows]
        tq = np.atleast_1d(np.asarray(t, dtype=np.float64))
        if tq.size and (tq.min() < ts[0] - 1e-9 or tq.max() > ts[-1] + 1e-9):
            raise ValueError(
                f"times outside the ephemeris of satellite {satellite} "
                f"([{ts[0]:g}, {ts[-1]:g}] s)")
        spline = CubicHermiteSpline(ts, self.position[rows],
                                    self.velocity[rows], axis=0)
        return np.asarray(spline(np.clip(tq, ts[0], ts[-1])))


def geodetic(r: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
    """Geodetic latitude, longitude (deg) and height (m) of Earth-fixed
    positions on the WGS84 ellipsoid (Bowring's method, two iterations:
    well under a metre in low Earth orbit).

    Examples
    --------
    >>> lat, lon, h = geodetic([[6378137.0 + 500e3, 0.0, 0.0]])
    >>> float(lat[0]), float(lon[0]), round(float(h[0]))
    (0.0, 0.0, 500000)
    """
    r = np.atleast_2d(np.asarray(r, dtype=np.float64))
    x, y, z = r[:, 0], r[:, 1], r[:, 2]
    a, f = WGS84_A, WGS84_F
    b = a * (1 - f)
    e2 = f * (2 - f)
    ep2 = e2 / (1 - e2)
    p = np.hypot(x, y)
    beta = np.arctan2(z * a, p * b)
    for _ in range(2):
        phi = np.arctan2(z + ep2 * b * np.sin(beta) ** 3,
                         p - e2 * a * np.cos(beta) ** 3)
        beta = np.arctan2((1 - f) * np.sin(phi), np.cos(phi))
    n = a / np.sqrt(1 - e2 * np.sin(phi) ** 2)
    h = p * np.cos(phi) + z * np.sin(phi) - a * a / n
    return np.degrees(phi), np.degrees(np.arctan2(y, x)), h


def ecef_of(lat: ArrayLike, lon: ArrayLike, alt: ArrayLike) -> NDArray:
    """Earth-fixed positions (m) of geodetic points (deg, deg, m)."""
    phi = np.radians(np.asarray(lat, dtype=np.float64))
    lam = np.radians(np.asarray(lon, dtype=np.float64))
    h = np.asarray(alt, dtype=np.float64)
    e2 = WGS84_F * (2 - WGS84_F)
    n = WGS84_A / np.sqrt(1 - e2 * np.sin(phi) ** 2)
    return np.stack([(n + h) * np.cos(phi) * np.cos(lam),
                     (n + h) * np.cos(phi) * np.sin(lam),
                     (n * (1 - e2) + h) * np.sin(phi)], axis=-1)


def off_nadir(satellite_r: ArrayLike, target_r: ArrayLike) -> NDArray:
    """Off-nadir angle (deg) of the line of sight from satellite to target:
    the angle between it and the direction to the Earth's centre (both
    positions Earth-fixed, m; broadcasting).

    Examples
    --------
    >>> float(off_nadir([7e6, 0, 0], [6.4e6, 0, 0]))
    0.0
    """
    s = np.asarray(satellite_r, dtype=np.float64)
    los = np.asarray(target_r, dtype=np.float64) - s
    nadir = -s
    cos = np.einsum("...i,...i->...", los, nadir) / (
        np.linalg.norm(los, axis=-1) * np.linalg.norm(nadir, axis=-1))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
