"""brahe set up offline and deterministically; epochs and the time grid.

Every module that touches brahe imports it through :func:`brahe`, which sets
``BRAHE_NETWORK_MODE=offline`` before the first import and installs the EOP
series embedded in the wheel (IERS C04, held constant past its end). Nothing
is read from or written to the brahe cache, so two runs on two machines see
the same Earth orientation and give the same bytes.
"""

from __future__ import annotations

import os
from datetime import datetime
from functools import cache
from types import ModuleType

import numpy as np
from numpy.typing import NDArray

__all__ = ["brahe", "epoch_of", "grid_epochs", "grid_rotations", "time_grid"]


@cache
def brahe() -> ModuleType:
    """The brahe module, offline, with the embedded C04 EOP installed.

    ``initialize_eop()`` is avoided on purpose: it writes a cache file and,
    when that file is older than a week, tries the network.
    """
    os.environ["BRAHE_NETWORK_MODE"] = "offline"
    import brahe as bh

    bh.set_global_eop_provider_from_file_provider(
        bh.FileEOPProvider.from_default_c04(True, "Hold")
    )
    return bh


def epoch_of(iso: str):  # -> bh.Epoch
    """brahe Epoch (UTC) of an ISO-8601 UTC string."""
    bh = brahe()
    dt = datetime.fromisoformat(iso.replace("Z", "+00:00"))
    sec = dt.second + dt.microsecond * 1e-6
    return bh.Epoch.from_datetime(
        dt.year, dt.month, dt.day, dt.hour, dt.minute, sec, 0.0,
        bh.TimeSystem.UTC,
    )


def time_grid(horizon: float, step: float) -> NDArray[np.float64]:
    """Uniform grid ``0, step, ...`` up to ``horizon`` (inclusive if it
    falls on the grid), s since epoch."""
    n = int(np.floor(horizon / step + 1e-9)) + 1
    return np.arange(n, dtype=np.float64) * step


def grid_epochs(epoch_iso: str, t: NDArray[np.float64]) -> list:
    """brahe Epochs of the grid times (list, as brahe's batch calls want)."""
    e0 = epoch_of(epoch_iso)
    return [e0 + float(x) for x in t]


def grid_rotations(epoch_iso: str, t: NDArray[np.float64]) -> NDArray:
    """``(T, 3, 3)`` GCRF->ITRF rotations (IAU 2006/2000A, C04 EOP).

    Computed once per grid and shared by every trajectory on it: the
    rotation costs ~40 us an epoch, the einsum that applies it ~2 ns.
    """
    bh = brahe()
    return np.asarray(
        bh.rotation_eci_to_ecef(grid_epochs(epoch_iso, t)), dtype=np.float64
    )
