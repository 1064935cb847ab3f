"""A solver-neutral sparse MILP: the one model every front end reads.

The formulations (:mod:`.pairwise`, :mod:`.flow`) and objectives
(:mod:`.objective`) build blocks of columns and rows with numpy and
scipy.sparse; :class:`LinearModel` stacks them. Each block keeps a name, so
the Pyomo front end can give every variable family and constraint family a
readable name, while the highspy front end passes the whole matrix at once
(one call instead of one Python object per variable: that is what makes a
400,000-column model cheap to build).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

__all__ = ["ColumnBlock", "LinearModel", "RowBlock"]


@dataclass(frozen=True)
class ColumnBlock:
    """A family of variables: ``size`` columns ``offset..offset+size-1``."""

    name: str
    offset: int
    size: int
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    integer: bool


@dataclass(frozen=True)
class RowBlock:
    """A family of constraints ``lower <= A[rows] x <= upper``."""

    name: str
    offset: int
    size: int


@dataclass
class LinearModel:
    """``max c x`` s.t. ``row_lo <= A x <= row_hi``, bounds, integrality.

    Built incrementally with :meth:`add_columns` and :meth:`add_rows`, then
    frozen into CSR form by :meth:`matrix`.

    Attributes
    ----------
    x
        Offset of the collect variables ``x_c`` (always the first block), so
        ``solution[:num_collects]`` is the chosen-collect indicator.
    """

    columns: list[ColumnBlock] = field(default_factory=list)
    rows: list[RowBlock] = field(default_factory=list)
    _coo: list[tuple[NDArray, NDArray, NDArray]] = field(default_factory=list)
    _lo: list[NDArray] = field(default_factory=list)
    _hi: list[NDArray] = field(default_factory=list)
    cost: NDArray[np.float64] | None = None
    offset: float = 0.0  # constant term of the objective
    _csr: sp.csr_matrix | None = None

    @property
    def num_cols(self) -> int:
        return sum(b.size for b in self.columns)

    @property
    def num_rows(self) -> int:
        return sum(b.size for b in self.rows)

    def block(self, name: str) -> ColumnBlock:
        """The column block called ``name``."""
        for b in self.columns:
            if b.name == name:
                return b
        raise KeyError(name)

    def add_columns(
        self,
        name: str,
        size: int,
        lower: float | NDArray = 0.0,
        upper: float | NDArray = 1.0,
        integer: bool = False,
    ) -> int:
        """Append a variable family; returns its first column index."""
        off = self.num_cols
        lo = np.broadcast_to(np.asarray(lower, float), (size,)).copy()
        hi = np.broadcast_to(np.asarray(upper, float), (size,)).copy()
        self.columns.append(ColumnBlock(name, off, int(size), lo, hi, integer))
        self._csr = None
        return off

    def add_rows(
        self,
        name: str,
        size: int,
        row: NDArray,
        col: NDArray,
        val: NDArray | float,
        lower: float | NDArray,
        upper: float | NDArray,
    ) -> int:
        """Append ``size`` rows from COO triplets (``row`` local to block)."""
        off = self.num_rows
        row = np.asarray(row, dtype=np.int64)
        col = np.asarray(col, dtype=np.int64)
        val = np.broadcast_to(np.asarray(val, float), row.shape).copy()
        self._coo.append((row + off, col, val))
        self._lo.append(np.broadcast_to(np.asarray(lower, float), (size,)))
        self._hi.append(np.broadcast_to(np.asarray(upper, float), (size,)))
        self.rows.append(RowBlock(name, off, int(size)))
        self._csr = None
        return off

    def matrix(self) -> sp.csr_matrix:
        """The constraint matrix, CSR, duplicates summed."""
        if self._csr is None:
            if self._coo:
                r = np.concatenate([t[0] for t in self._coo])
                c = np.concatenate([t[1] for t in self._coo])
                v = np.concatenate([t[2] for t in self._coo])
            else:
                r = c = np.zeros(0, np.int64)
                v = np.zeros(0)
            a = sp.csr_matrix(
                (v, (r, c)), shape=(self.num_rows, self.num_cols)
            )
            a.sum_duplicates()
            self._csr = a
        return self._csr

    @property
    def row_lower(self) -> NDArray[np.float64]:
        return np.concatenate(self._lo) if self._lo else np.zeros(0)

    @property
    def row_upper(self) -> NDArray[np.float64]:
        return np.concatenate(self._hi) if self._hi else np.zeros(0)

    @property
    def col_lower(self) -> NDArray[np.float64]:
        return np.concatenate([b.lower for b in self.columns])

    @property
    def col_upper(self) -> NDArray[np.float64]:
        return np.concatenate([b.upper for b in self.columns])

    @property
    def integrality(self) -> NDArray[np.bool_]:
        return np.concatenate(
            [np.full(b.size, b.integer) for b in self.columns]
        )

    def objective(self) -> NDArray[np.float64]:
        """Cost vector (maximised), zero where not set."""
        c = np.zeros(self.num_cols)
        if self.cost is not None:
            c[: self.cost.shape[0]] = self.cost
        return c
