"""Plain fixed-width tables for the CLI (no extra dependency)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

__all__ = ["fmt", "table"]


def fmt(value: Any, digits: int = 2) -> str:
    """Format a cell: floats with ``digits`` decimals, None as '-'."""
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:,.{digits}f}"
    if isinstance(value, int):
        return f"{value:,}"
    return str(value)


def table(
    rows: Sequence[Sequence[Any]], header: Sequence[str] | None = None
) -> str:
    """Right-align numbers, left-align text; one space-padded line a row."""
    cells = [[fmt(v) for v in r] for r in rows]
    head = list(header) if header else None
    allrows = ([head] if head else []) + cells
    if not allrows:
        return ""
    ncol = max(len(r) for r in allrows)
    width = [max(len(r[i]) for r in allrows if i < len(r)) for i in range(ncol)]
    numeric = [
        all(
            isinstance(r[i], int | float) or r[i] is None
            for r in rows if i < len(r)
        )
        for i in range(ncol)
    ]

    def line(r: Sequence[str]) -> str:
        return "  ".join(
            (c.rjust(width[i]) if numeric[i] else c.ljust(width[i]))
            for i, c in enumerate(r)
        ).rstrip()

    out = []
    if head:
        out.append(line(head))
        out.append("  ".join("-" * w for w in width))
    out.extend(line(r) for r in cells)
    return "\n".join(out)
