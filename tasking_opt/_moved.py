"""Old module paths that keep working after modules moved.

``import tasking_opt.generate`` (say) imports
:mod:`tasking_opt.engine.generate` and registers it under both names, so
code written against the old layout runs unchanged. New code uses the new
paths (docs/api.md).
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
from types import ModuleType

__all__ = ["MOVED", "install"]

#: old module name -> new module name
MOVED: dict[str, str] = {
    "tasking_opt.access": "tasking_opt.engine.access",
    "tasking_opt.agility": "tasking_opt.engine.agility",
    "tasking_opt.collects": "tasking_opt.engine.collects",
    "tasking_opt.generate": "tasking_opt.engine.generate",
    "tasking_opt.orbit": "tasking_opt.engine.orbit",
    "tasking_opt.scenario": "tasking_opt.engine.scenario",
    "tasking_opt.synthetic": "tasking_opt.engine.synthetic",
    "tasking_opt.targets": "tasking_opt.engine.targets",
    "tasking_opt.experiments": "tasking_opt.studies.experiments",
    "tasking_opt.paper": "tasking_opt.studies.paper",
    "tasking_opt.reproduce": "tasking_opt.studies.reproduce",
    "tasking_opt.uncertainty": "tasking_opt.studies.spread",
    "tasking_opt.solvers.chains": "tasking_opt.solvers.paths.chains",
    "tasking_opt.solvers.ngchains": "tasking_opt.solvers.paths.ngchains",
    "tasking_opt.solvers.greedy": "tasking_opt.solvers.heuristics.greedy",
    "tasking_opt.solvers.local_search":
        "tasking_opt.solvers.heuristics.local_search",
    "tasking_opt.solvers.graph.paper": "tasking_opt.solvers.paths.paper",
    "tasking_opt.solvers.milp.build":
        "tasking_opt.solvers.milp.formulations.build",
    "tasking_opt.solvers.milp.clique":
        "tasking_opt.solvers.milp.formulations.clique",
    "tasking_opt.solvers.milp.conflicts":
        "tasking_opt.solvers.milp.formulations.conflicts",
    "tasking_opt.solvers.milp.flow":
        "tasking_opt.solvers.milp.formulations.flow",
    "tasking_opt.solvers.milp.model":
        "tasking_opt.solvers.milp.formulations.model",
    "tasking_opt.solvers.milp.objective":
        "tasking_opt.solvers.milp.formulations.objective",
    "tasking_opt.solvers.milp.pairwise":
        "tasking_opt.solvers.milp.formulations.pairwise",
    "tasking_opt.solvers.milp.subset":
        "tasking_opt.solvers.paths.restricted",
    "tasking_opt.solvers.milp.matrix": "tasking_opt.solvers.milp.backends.highs",
    "tasking_opt.solvers.milp.pyomo_model":
        "tasking_opt.solvers.milp.backends.pyomo",
    "tasking_opt.solvers.milp.cvxpy_model":
        "tasking_opt.solvers.milp.backends.cvxpy",
    "tasking_opt.solvers.milp.components":
        "tasking_opt.solvers.milp.methods.components",
    "tasking_opt.solvers.milp.fixing": "tasking_opt.solvers.milp.methods.fixing",
    "tasking_opt.solvers.milp.lagrangian": "tasking_opt.solvers.paths.lagrangian",
    "tasking_opt.solvers.milp.paths": "tasking_opt.solvers.paths.values",
    "tasking_opt.solvers.milp.decompose": "tasking_opt.solvers.milp.methods.lns",
}


def _target(fullname: str) -> str | None:
    """The new name of ``fullname`` or of a module below a moved package."""
    if fullname in MOVED:
        return MOVED[fullname]
    head, _, tail = fullname.rpartition(".")
    while head:
        if head in MOVED:
            return MOVED[head] + fullname[len(head):]
        head = head.rpartition(".")[0]
    return None


class _Alias(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds an old module name and loads it as the new module itself."""

    def find_spec(self, fullname, path, target=None):
        new = _target(fullname)
        if new is None:
            return None
        spec = importlib.machinery.ModuleSpec(fullname, self)
        spec.submodule_search_locations = None
        return spec

    def create_module(self, spec) -> ModuleType:
        # the module object is the new one: one module, two names
        return importlib.import_module(_target(spec.name))

    def exec_module(self, module: ModuleType) -> None:
        pass


def install() -> None:
    """Put the alias finder first on ``sys.meta_path`` (once): a module
    below a moved package (``tasking_opt.orbit.linear``) would otherwise be
    found through the package's path and loaded a second time."""
    if not any(isinstance(f, _Alias) for f in sys.meta_path):
        sys.meta_path.insert(0, _Alias())
