"""Ground targets: WRS-2 scene grid, land filter, target files.

Importing this package is cheap; the land mask is read on the first call
of :func:`land_scenes` or :func:`land_or_coast`.
"""

from __future__ import annotations

from .files import random_subset as random_subset
from .files import read_targets as read_targets
from .land import land_or_coast as land_or_coast
from .land import land_scenes as land_scenes
from .land import wrs2_targets as wrs2_targets
from .wrs2 import DAYTIME_ROWS as DAYTIME_ROWS
from .wrs2 import Scenes as Scenes
from .wrs2 import scene_centres as scene_centres
from .wrs2 import wrs2_scenes as wrs2_scenes

__all__ = [
    "DAYTIME_ROWS",
    "Scenes",
    "land_or_coast",
    "land_scenes",
    "random_subset",
    "read_targets",
    "scene_centres",
    "wrs2_scenes",
    "wrs2_targets",
]
