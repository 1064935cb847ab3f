"""Run the Examples sections of the public modules as doctests."""

from __future__ import annotations

import doctest
import importlib

import pytest

MODULES = [
    "tasking_opt.engine.agility",
    "tasking_opt.evaluate",
    "tasking_opt.instance",
    "tasking_opt.io",
    "tasking_opt.plan",
    "tasking_opt.solvers",
    "tasking_opt.solvers.paths.chains",
]


@pytest.mark.parametrize("name", MODULES)
def test_doctests(name):
    mod = importlib.import_module(name)
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0
