"""Test helpers: cached reading of files in tests/data."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from tasking_opt import io

DATA = Path(__file__).parent / "data"


@lru_cache
def read(name: str):
    """Read tests/data/<name> (cached: instances are immutable)."""
    return io.read(DATA / name)
