"""The Landsat Worldwide Reference System 2 (WRS-2) scene grid.

WRS-2 indexes Landsat 4-9 scenes by path and row. It is defined by a
reference orbit: circular, 705 km nominal altitude, 98.2 deg inclination,
sun-synchronous, repeating its ground track after 233 orbits in 16 days.
Each of the 233 repeat orbits is a *path*; path 1 crosses the equator on
its descending (daytime) pass at 64.60 deg W and the numbers increase
westward, so neighbouring paths are 360/233 deg apart. Each orbit is cut
into 248 *rows* of equal arc length; row 60 is centred on the descending
node, rows increase southward along the descending pass, and row 1 lies
just past the northern vertex.

Scene centres follow from that geometry alone (no table is shipped):

* Argument of latitude of row ``r`` (from the ascending node):
  ``u = 180 deg + (r - 60) * 360/248``.
* Geocentric latitude ``asin(sin i sin u)``; longitude relative to the
  descending node ``atan2(cos i sin u, cos u) - 180 deg``.
* The Earth turns under the orbit plane once per mean solar day (the plane
  is sun-synchronous), i.e. by ``16/233`` of a turn per nodal period, so a
  point ``u - 180 deg`` along the orbit from the node is shifted west by
  ``(u - 180 deg) * 16/233``.
* The centre is where the geocentric direction meets the WGS84 ellipsoid;
  its geodetic latitude is ``atan(tan(lat_c) / (1 - e^2))``.

These centres agree with the sampled WRS-2 lists of the paper's authors to
well under a metre.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...instance import Targets

__all__ = [
    "DAYTIME_ROWS",
    "EQUATOR_ROW",
    "INCLINATION",
    "NOMINAL_ALTITUDE",
    "NUM_PATHS",
    "NUM_ROWS",
    "PATH1_NODE_LONGITUDE",
    "REPEAT_DAYS",
    "Scenes",
    "scene_centres",
    "wrs2_scenes",
]

NUM_PATHS = 233
NUM_ROWS = 248
REPEAT_DAYS = 16
INCLINATION = 98.2  # deg
NOMINAL_ALTITUDE = 705e3  # m; the ground track does not depend on it
EQUATOR_ROW = 60  # centred on the descending node
PATH1_NODE_LONGITUDE = -64.60  # deg, descending node of path 1

# The daytime rows: the descending half of the orbit from the northern
# vertex (row 246) over row 1 to the southern vertex (row 122), plus the
# ascending rows 123-141 over Antarctica, which are sunlit in the austral
# summer. These are the rows of the paper's authors' scene list.
DAYTIME_ROWS: NDArray[np.int16] = np.concatenate(
    [np.arange(1, 142), np.arange(246, 249)]
).astype(np.int16)
DAYTIME_ROWS.setflags(write=False)

_WGS84_E2 = (1.0 / 298.257223563) * (2.0 - 1.0 / 298.257223563)


def scene_centres(
    path: ArrayLike, row: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Geodetic centres of WRS-2 scenes.

    Parameters
    ----------
    path
        Path numbers, 1..233.
    row
        Row numbers, 1..248 (broadcast with ``path``).

    Returns
    -------
    lat, lon
        Geodetic latitude and longitude in [-180, 180), deg.

    Raises
    ------
    ValueError
        For a path or row out of range.

    Examples
    --------
    >>> lat, lon = scene_centres(1, 60)
    >>> float(lat), round(float(lon), 2)
    (0.0, -64.6)
    """
    path, row = np.broadcast_arrays(np.asarray(path), np.asarray(row))
    if path.size and (path.min() < 1 or path.max() > NUM_PATHS):
        raise ValueError(f"WRS-2 paths are 1..{NUM_PATHS}")
    if row.size and (row.min() < 1 or row.max() > NUM_ROWS):
        raise ValueError(f"WRS-2 rows are 1..{NUM_ROWS}")
    inc = np.radians(INCLINATION)
    # angle travelled along the orbit since the descending node
    du = np.radians((row.astype(np.float64) - EQUATOR_ROW) * 360.0 / NUM_ROWS)
    u = np.pi + du
    lat_c = np.arcsin(np.sin(inc) * np.sin(u))
    along = np.arctan2(np.cos(inc) * np.sin(u), np.cos(u)) - np.pi
    spin = du * REPEAT_DAYS / NUM_PATHS
    node = np.radians(
        PATH1_NODE_LONGITUDE - (path - 1) * 360.0 / NUM_PATHS
    )
    lon = np.degrees(np.mod(node + along - spin + np.pi, 2 * np.pi) - np.pi)
    lat = np.degrees(np.arctan(np.tan(lat_c) / (1.0 - _WGS84_E2)))
    # sin(pi) is 1e-16, not 0: put the node row exactly on the equator
    lat = np.where(row == EQUATOR_ROW, 0.0, lat)
    return lat, lon


@dataclass(frozen=True, eq=False)
class Scenes:
    """A set of WRS-2 scenes.

    Parameters
    ----------
    path, row
        ``(n,)`` path and row numbers.
    lat, lon
        ``(n,)`` geodetic scene centres, deg.
    """

    path: NDArray[np.int16]
    row: NDArray[np.int16]
    lat: NDArray[np.float64]
    lon: NDArray[np.float64]

    def __len__(self) -> int:
        return int(self.path.shape[0])

    @property
    def ids(self) -> tuple[str, ...]:
        """Scene ids ``"wrs2-PPP-RRR"``."""
        return tuple(
            f"wrs2-{p:03d}-{r:03d}"
            for p, r in zip(self.path.tolist(), self.row.tolist(), strict=True)
        )

    def select(self, mask_or_index: ArrayLike) -> Scenes:
        """The scenes picked by a boolean mask or an index array."""
        sel = np.asarray(mask_or_index)
        return Scenes(
            self.path[sel], self.row[sel], self.lat[sel], self.lon[sel]
        )

    def to_targets(self, reward: float = 1.0) -> Targets:
        """Targets at the scene centres, on the ellipsoid, equal reward."""
        n = len(self)
        return Targets(
            self.ids,
            self.lat,
            self.lon,
            np.zeros(n),
            np.full(n, float(reward)),
        )


def wrs2_scenes(rows: ArrayLike | None = None) -> Scenes:
    """Every scene of the given rows, for all 233 paths.

    Parameters
    ----------
    rows
        Row numbers (default: all 248).

    Returns
    -------
    Scenes
        Ordered by path, then row.

    Examples
    --------
    >>> len(wrs2_scenes()), len(wrs2_scenes(DAYTIME_ROWS))
    (57784, 33552)
    """
    rows = (
        np.arange(1, NUM_ROWS + 1)
        if rows is None
        else np.unique(np.asarray(rows))
    )
    path, row = np.meshgrid(
        np.arange(1, NUM_PATHS + 1), rows, indexing="ij"
    )
    path, row = path.ravel().astype(np.int16), row.ravel().astype(np.int16)
    lat, lon = scene_centres(path, row)
    return Scenes(path, row, lat, lon)
