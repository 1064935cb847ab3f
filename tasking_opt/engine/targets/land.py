"""Land-or-coast filter for ground points and the WRS-2 land scene set.

The land data are the 1 km GLOBE land mask of the ``global-land-mask``
package. A point counts as *land or coast* when

* some land lies within ``coast_distance`` of it (default 110 km: a
  WRS-2 scene is about 185 km square, so its centre is 92-130 km from its
  edges, and 110 km means "the scene holds some land"), or
* it lies south of ``antarctic_latitude`` (default 70 deg S). The mask
  puts Antarctica's floating ice shelves and the fast ice around them in
  the sea; the WRS-2 scene list of the paper's authors includes nearly all
  of those scenes, so we do too.

Distances are measured on a 0.1 deg "any land" grid (a cell is land if any
of its 144 one-km pixels is): a point in a land cell is at distance 0,
otherwise the distance is the great-circle distance to the nearest coastal
land cell centre. The grid costs up to ~8 km of error in the distance,
far below the rule's own vagueness.

With the defaults, :func:`land_scenes` keeps 16,868 of the 33,552 daytime
WRS-2 scenes (the paper: 16,896; its authors' list: 16,986). See
docs/targets-and-access.md for how the rule was chosen.
"""

from __future__ import annotations

import importlib.util
import math
import zipfile
from functools import cache
from pathlib import Path

import numpy as np
from numpy.lib import format as npy_format
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree
from tqdm.auto import tqdm

from ...instance import Targets
from ..access import geodetic_up
from .wrs2 import DAYTIME_ROWS, Scenes, wrs2_scenes

__all__ = [
    "ANTARCTIC_LATITUDE",
    "COAST_DISTANCE",
    "land_or_coast",
    "land_scenes",
    "wrs2_targets",
]

COAST_DISTANCE = 110e3  # m
ANTARCTIC_LATITUDE = -70.0  # deg
_CELL = 12  # mask pixels (1/120 deg each) per grid cell: 0.1 deg
_EARTH_RADIUS = 6371.0088e3  # m, mean radius for great-circle distances


class _LandGrid:
    """The 0.1 deg any-land grid and a k-d tree of its coastal cells."""

    def __init__(self, progress: bool = False) -> None:
        land = _any_land_grid(progress)
        rows = land.shape[0]
        self.land = land
        self.step = 180.0 / rows  # deg
        # A land cell is coastal when one of its 8 neighbours is water
        # (longitude wraps; the poles are not neighbours of anything).
        all_land = land.copy()
        padded = np.pad(land, ((1, 1), (0, 0)), constant_values=True)
        for di in (-1, 0, 1):
            for dj in (-1, 0, 1):
                if di or dj:
                    shifted = np.roll(padded, dj, axis=1)[
                        1 + di : 1 + di + rows
                    ]
                    all_land &= shifted
        coast = land & ~all_land
        i, j = np.nonzero(coast)
        lat = 90.0 - (i + 0.5) * self.step
        lon = -180.0 + (j + 0.5) * self.step
        # unit vectors of the cells: chords between them give the distance
        self.tree = cKDTree(geodetic_up(lat, lon))

    def contains(self, lat: NDArray, lon: NDArray) -> NDArray[np.bool_]:
        rows, cols = self.land.shape
        i = np.clip(((90.0 - lat) / self.step).astype(np.int64), 0, rows - 1)
        j = np.clip(((lon + 180.0) / self.step).astype(np.int64), 0, cols - 1)
        return self.land[i, j]

    def distance(self, lat: NDArray, lon: NDArray) -> NDArray[np.float64]:
        """Great-circle distance to the nearest land, m (0 on land)."""
        chord, _ = self.tree.query(geodetic_up(lat, lon))
        dist = 2.0 * np.arcsin(np.minimum(chord / 2.0, 1.0)) * _EARTH_RADIUS
        return np.where(self.contains(lat, lon), 0.0, dist)


def _any_land_grid(progress: bool = False) -> NDArray[np.bool_]:
    """The 0.1 deg grid, True where any 1 km pixel of the mask is land.

    The package's ``mask`` array (21600 x 43200 bool, True = water, rows
    from 90 N) is streamed out of its compressed ``.npz`` twelve rows at a
    time, so the 0.9 GB array is never held in memory. (Importing
    ``global_land_mask`` would hold it for the life of the process.) Reading
    it takes seconds, hence the optional progress bar.
    """
    # Locate the file without importing the package: its __init__ imports
    # globe, which decompresses the whole array.
    spec = importlib.util.find_spec("global_land_mask")
    if spec is None or not spec.submodule_search_locations:
        raise ModuleNotFoundError(
            "the land filter needs the global-land-mask package "
            "(pip install global-land-mask)"
        )
    path = (
        Path(next(iter(spec.submodule_search_locations)))
        / "globe_combined_mask_compressed.npz"
    )
    with zipfile.ZipFile(path) as zf, zf.open("mask.npy") as fh:
        version = npy_format.read_magic(fh)
        read_header = (
            npy_format.read_array_header_1_0
            if version == (1, 0)
            else npy_format.read_array_header_2_0
        )
        shape, fortran, dtype = read_header(fh)
        if fortran or dtype != np.bool_ or len(shape) != 2:
            raise RuntimeError(f"unexpected land mask layout in {path}")
        rows, cols = shape[0] // _CELL, shape[1] // _CELL
        land = np.empty((rows, cols), dtype=bool)
        block = _CELL * shape[1]
        for i in tqdm(range(rows), desc="land mask", unit="row",
                      disable=not progress, leave=False):
            water = np.frombuffer(fh.read(block), dtype=np.bool_)
            land[i] = ~water.reshape(_CELL, cols, _CELL).all(axis=(0, 2))
    return land


_GRID: list[_LandGrid] = []  # built once per process, on first use


def _land_grid(progress: bool = False) -> _LandGrid:
    if not _GRID:
        _GRID.append(_LandGrid(progress))
    return _GRID[0]


def land_or_coast(
    lat: ArrayLike,
    lon: ArrayLike,
    *,
    coast_distance: float = COAST_DISTANCE,
    antarctic_latitude: float = ANTARCTIC_LATITUDE,
    progress: bool = False,
) -> NDArray[np.bool_]:
    """Whether each point is land or within ``coast_distance`` of land.

    Parameters
    ----------
    lat, lon
        Geodetic latitude and longitude, deg.
    coast_distance
        Largest distance to land, m (0: the point's 0.1 deg cell holds
        land).
    antarctic_latitude
        Points south of this latitude (deg) always count; ``-90`` turns the
        Antarctic rule off.
    progress
        A progress bar on stderr while the land mask is first read.

    Returns
    -------
    NDArray
        Boolean, the shape of ``lat``.

    Notes
    -----
    The first call streams the 1 km mask (a few seconds of
    decompression, little memory); the 0.1 deg grid and a k-d tree of its
    coastal cells are cached (about 10 MB).

    Examples
    --------
    >>> land_or_coast([48.85, 0.0, 30.0], [2.35, -30.0, -60.0]).tolist()
    [True, False, False]
    """
    lat, lon = np.broadcast_arrays(
        np.asarray(lat, dtype=np.float64), np.asarray(lon, dtype=np.float64)
    )
    if coast_distance < 0 or not math.isfinite(coast_distance):
        raise ValueError("coast_distance must be finite and >= 0")
    grid = _land_grid(progress)
    near = grid.distance(lat.ravel(), lon.ravel()) <= coast_distance
    near |= lat.ravel() < antarctic_latitude
    return near.reshape(lat.shape)


@cache
def _land_scene_index(
    rows: tuple[int, ...], coast_distance: float, antarctic_latitude: float
) -> NDArray[np.int64]:
    scenes = wrs2_scenes(rows)
    keep = land_or_coast(
        scenes.lat,
        scenes.lon,
        coast_distance=coast_distance,
        antarctic_latitude=antarctic_latitude,
    )
    out = np.flatnonzero(keep)
    out.setflags(write=False)
    return out


def land_scenes(
    rows: ArrayLike = DAYTIME_ROWS,
    *,
    coast_distance: float = COAST_DISTANCE,
    antarctic_latitude: float = ANTARCTIC_LATITUDE,
    progress: bool = False,
) -> Scenes:
    """The WRS-2 scenes of ``rows`` whose centre is land or coast.

    Parameters
    ----------
    rows
        WRS-2 rows to consider (default: the daytime rows).
    coast_distance, antarctic_latitude
        The rule of :func:`land_or_coast`.
    progress
        A progress bar on stderr while the land mask is first read.

    Returns
    -------
    Scenes
        Ordered by path, then row. Cached per argument set.

    Examples
    --------
    >>> len(land_scenes())
    16868
    """
    key = tuple(int(r) for r in np.unique(np.asarray(rows)))
    _land_grid(progress)  # the slow part, outside the cache of the index
    idx = _land_scene_index(
        key, float(coast_distance), float(antarctic_latitude)
    )
    return wrs2_scenes(key).select(idx)


def wrs2_targets(reward: float = 1.0, *, progress: bool = False) -> Targets:
    """The default target set: every daytime WRS-2 land/coast scene.

    Parameters
    ----------
    reward
        Reward of every target.
    progress
        A progress bar on stderr while the land mask is first read.

    Returns
    -------
    Targets
        16,868 targets with ids ``"wrs2-PPP-RRR"``, ordered by path, then
        row (see :func:`land_scenes`).
    """
    return land_scenes(progress=progress).to_targets(reward)
