"""Run the Examples sections of every module of the package as doctests.

The modules are found by walking the installed package, so a new module's
examples run without being listed here.
"""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import tasking_opt


def package_modules() -> list[str]:
    """Dotted names of every module of tasking_opt but ``__main__``."""
    names = ["tasking_opt"]
    for info in pkgutil.walk_packages(tasking_opt.__path__, "tasking_opt."):
        if info.name.rsplit(".", 1)[-1] != "__main__":
            names.append(info.name)
    return sorted(names)


MODULES = package_modules()


def test_the_walk_reaches_nested_modules():
    assert "tasking_opt.engine.orbit.initial" in MODULES
    assert "tasking_opt.solvers.milp.formulations.clique" in MODULES
    assert not any(n.endswith("__main__") for n in MODULES)


@pytest.mark.parametrize("name", MODULES)
def test_doctests(name: str):
    try:
        mod = importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name and not exc.name.startswith("tasking_opt"):
            pytest.skip(f"optional dependency {exc.name} is not installed")
        raise
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    report: list[str] = []
    for test in doctest.DocTestFinder().find(mod):
        runner.run(test, out=report.append)
    assert runner.failures == 0, "".join(report)
