"""The satellites of an instance: names, agility and where each orbit came from.

An instance holds ``S >= 1`` satellites. Windows carry the index of the
satellite that sees them, and collects inherit it from their window. Each
satellite has its own slew model: transitions exist only between collects
of one satellite, each built with that satellite's agility
(docs/fleets.md, "How a fleet is planned").
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import InvalidInstanceError
from .transitions import SlewModel

__all__ = ["DEFAULT_SATELLITE", "ORBIT_SOURCES", "Satellites"]

#: Name of the one satellite of an instance made without a satellites table
#: (format versions 1 and 2, hand-made instances).
DEFAULT_SATELLITE = "sat-0"
#: Where an orbit came from: elements, a two-line set, a Cartesian state,
#: or not known (orbit-free synthetic instances, files older than version 3).
ORBIT_SOURCES = ("keplerian", "tle", "state", "unknown")


@dataclass(frozen=True, eq=False)
class Satellites:
    """The satellites table: one row per satellite.

    Parameters
    ----------
    name
        Unique, non-empty names.
    slew_rate
        ``(S,)`` slew rate of each satellite, deg/s, > 0.
    settle_time
        ``(S,)`` settle time after each slew, s, >= 0.
    orbit_source
        Where each orbit came from, one of :data:`ORBIT_SOURCES`.

    Examples
    --------
    >>> sats = Satellites(("a", "b"), [1.0, 2.0], [2.0, 1.0],
    ...                   ("keplerian", "tle"))
    >>> len(sats), sats.slew(1)
    (2, SlewModel(rate=2.0, settle=1.0))
    >>> sats.envelope()
    SlewModel(rate=1.0, settle=2.0)
    """

    name: tuple[str, ...]
    slew_rate: NDArray[np.float64]
    settle_time: NDArray[np.float64]
    orbit_source: tuple[str, ...]

    def __post_init__(self) -> None:
        names = _names(self.name)
        object.__setattr__(self, "name", names)
        s = len(names)
        if s == 0:
            raise InvalidInstanceError("satellites.name",
                                       "needs at least one satellite")
        for field, low in (("slew_rate", None), ("settle_time", 0.0)):
            arr = np.array(getattr(self, field), dtype=np.float64, copy=True)
            if arr.shape != (s,):
                raise InvalidInstanceError(
                    f"satellites.{field}",
                    f"must hold one number per satellite ({s}), got shape "
                    f"{arr.shape}")
            bad = ~np.isfinite(arr) | (arr <= 0 if low is None else arr < 0)
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                want = "> 0 deg/s" if low is None else ">= 0 s"
                raise InvalidInstanceError(
                    f"satellites.{field}",
                    f"satellite {names[i]!r}: must be {want}, got {arr[i]}")
            arr.setflags(write=False)
            object.__setattr__(self, field, arr)
        src = tuple(self.orbit_source)
        if len(src) != s:
            raise InvalidInstanceError(
                "satellites.orbit_source",
                f"must hold one entry per satellite ({s}), got {len(src)}")
        for nm, o in zip(names, src, strict=True):
            if o not in ORBIT_SOURCES:
                raise InvalidInstanceError(
                    "satellites.orbit_source",
                    f"satellite {nm!r}: {o!r} is not one of "
                    f"{', '.join(ORBIT_SOURCES)}")
        object.__setattr__(self, "orbit_source", src)

    @classmethod
    def single(cls, slew: SlewModel, name: str = DEFAULT_SATELLITE,
               orbit_source: str = "unknown") -> Satellites:
        """A table of one satellite with slew model ``slew``.

        Examples
        --------
        >>> Satellites.single(SlewModel(1.0, 2.0)).name
        ('sat-0',)
        """
        return cls((name,), [slew.rate], [slew.settle], (orbit_source,))

    def __len__(self) -> int:
        return len(self.name)

    def slew(self, s: int) -> SlewModel:
        """The slew model of satellite ``s``."""
        if not 0 <= int(s) < len(self):
            raise IndexError(f"satellite {s} out of range (0..{len(self) - 1})")
        return SlewModel(float(self.slew_rate[s]), float(self.settle_time[s]))

    def slews(self) -> list[SlewModel]:
        """The slew model of every satellite, in order."""
        return [self.slew(s) for s in range(len(self))]

    def envelope(self) -> SlewModel:
        """The slowest agility of the fleet: the lowest rate and the longest
        settle. Its horizon bounds every satellite's (a satellite never needs
        longer than it to turn), and it is each satellite's own model when
        they share agility."""
        return SlewModel(float(self.slew_rate.min()),
                         float(self.settle_time.max()))

    def index(self, name: str) -> int:
        """Index of the satellite called ``name`` (KeyError if none)."""
        try:
            return self.name.index(name)
        except ValueError:
            raise KeyError(f"no satellite {name!r}") from None

    def take(self, idx: ArrayLike) -> Satellites:
        """The satellites at indices ``idx``, in that order."""
        rows = np.asarray(idx, dtype=np.int64).reshape(-1).tolist()
        return Satellites(
            tuple(self.name[i] for i in rows), self.slew_rate[rows],
            self.settle_time[rows], tuple(self.orbit_source[i] for i in rows))

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, Satellites)
            and self.name == other.name
            and np.array_equal(self.slew_rate, other.slew_rate)
            and np.array_equal(self.settle_time, other.settle_time)
            and self.orbit_source == other.orbit_source
        )

    __hash__ = None  # type: ignore[assignment]


def _names(raw: Sequence[str]) -> tuple[str, ...]:
    if isinstance(raw, str):
        raise InvalidInstanceError("satellites.name",
                                   "must be a list of names, got one string")
    names = tuple(raw)
    if not all(isinstance(n, str) and n for n in names):
        raise InvalidInstanceError("satellites.name",
                                   "every name must be a non-empty string")
    seen: set[str] = set()
    for n in names:
        if n in seen:
            raise InvalidInstanceError("satellites.name",
                                       f"names must be unique, {n!r} repeats")
        seen.add(n)
    return names
