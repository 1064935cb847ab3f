"""Modules that moved keep their old import paths (tasking_opt/_moved.py)."""

from __future__ import annotations

import importlib

import pytest

from tasking_opt._moved import MOVED


@pytest.mark.parametrize("old", sorted(MOVED))
def test_old_module_path_imports_the_new_module(old):
    assert importlib.import_module(old) is importlib.import_module(MOVED[old])


def test_module_below_a_moved_package_imports_by_its_old_path():
    old = importlib.import_module("tasking_opt.orbit.linear")
    assert old is importlib.import_module("tasking_opt.engine.orbit.linear")


def test_old_from_import_gives_the_same_function():
    from tasking_opt.synthetic import random_instance as old

    from tasking_opt.engine.synthetic import random_instance as new

    assert old is new


def test_a_name_that_never_existed_still_fails():
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("tasking_opt.no_such_module")
