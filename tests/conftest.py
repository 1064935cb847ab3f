"""Shared fixtures: the tiny instances in tests/data, and synthetic ones."""

from __future__ import annotations

from pathlib import Path

import pytest

from tasking_opt.engine.synthetic import random_instance

from .helpers import DATA, read


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--solvers", default=None,
        help="comma-separated solvers for the all-solvers suite "
        "(default: every registered solver)",
    )


@pytest.fixture(scope="session")
def data_dir() -> Path:
    """tests/data."""
    return DATA


@pytest.fixture(scope="session")
def chain3():
    """Three targets, one collect each, 10 s apart, all compatible."""
    return read("chain3.npz")


@pytest.fixture(scope="session")
def two_windows():
    """Target X on two passes (two collects, then one later), target Y once."""
    return read("one_target_two_windows.npz")


@pytest.fixture(scope="session")
def random8():
    """Random synthetic instance: 8 targets, 3 h, seed 3, with eval set."""
    return read("random8.npz"), read("random8.eval.npz")


@pytest.fixture(scope="session")
def day1200():
    """Synthetic 24 h day with 1200 targets (about 27k collects)."""
    return random_instance(1200, horizon=86400.0, seed=1)
