"""The scenario files in models/ and their copies shipped in the package."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]


@pytest.mark.parametrize("name", ["paper.toml", "default.toml", "fleet.toml"])
def test_shipped_copy_matches_models(name):
    shipped = ROOT / "tasking_opt" / "data" / name
    assert shipped.read_bytes() == (ROOT / "models" / name).read_bytes()
