"""A plan: the collects a solver chose, in the order they are taken."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .exceptions import InvalidPlanError

__all__ = ["Plan"]


@dataclass(frozen=True, eq=False)
class Plan:
    """An ordered list of collect indices plus who made it and how.

    A plan is only data; whether it is feasible for an instance is the
    scorer's call (:func:`tasking_opt.evaluate.is_feasible`).

    Parameters
    ----------
    collects
        Collect indices in the order they are taken (time order).
    solver
        Name of the solver that made it.
    settings
        The solver's settings (JSON-able).
    instance_fingerprint
        Fingerprint of the instance it was made for, if known.
    max_collects_per_target
        How many collects of one target the plan may hold (1: the paper's
        problem; more: backup collects, of which a scenario counts the
        target's reward once).

    Examples
    --------
    >>> Plan([3, 7], solver="greedy").collects.tolist()
    [3, 7]
    """

    collects: NDArray[np.int64]
    solver: str = ""
    settings: Mapping[str, Any] = field(default_factory=dict)
    instance_fingerprint: str | None = None
    max_collects_per_target: int = 1

    def __post_init__(self) -> None:
        arr = np.asarray(self.collects)
        if arr.size == 0:
            arr = np.zeros(0, dtype=np.int64)
        if arr.ndim != 1 or arr.dtype.kind not in "iu":
            raise InvalidPlanError(
                "plan.collects", "must be a flat list of integer indices"
            )
        arr = arr.astype(np.int64)
        arr.setflags(write=False)
        object.__setattr__(self, "collects", arr)
        if not isinstance(self.solver, str):
            raise InvalidPlanError("plan.solver", "must be a string")
        object.__setattr__(self, "settings", dict(self.settings))
        m = self.max_collects_per_target
        if isinstance(m, bool) or not isinstance(m, (int, np.integer)) \
                or m < 1:
            raise InvalidPlanError(
                "plan.max_collects_per_target",
                f"must be an integer >= 1, got {m!r}",
            )
        object.__setattr__(self, "max_collects_per_target", int(m))

    def __len__(self) -> int:
        return int(self.collects.shape[0])

    def __eq__(self, other: object) -> bool:
        return (
            isinstance(other, Plan)
            and np.array_equal(self.collects, other.collects)
            and self.solver == other.solver
            and self.settings == other.settings
            and self.instance_fingerprint == other.instance_fingerprint
            and self.max_collects_per_target
            == other.max_collects_per_target
        )

    __hash__ = None  # type: ignore[assignment]

    @classmethod
    def from_indices(
        cls, collects: ArrayLike, start: NDArray, **kw: Any
    ) -> Plan:
        """A plan of ``collects`` put in time order by their ``start``."""
        idx = np.asarray(collects, dtype=np.int64)
        idx = idx[np.argsort(start[idx], kind="stable")]
        return cls(idx, **kw)
