"""tasking_opt: satellite image tasking under orbit prediction uncertainty.

The public surface: problem data (:class:`Instance`, :class:`EvaluationSet`,
:class:`Plan`), file I/O (:func:`read`, :func:`write`), the scorer
(:func:`score`, :func:`is_feasible`) and the solvers (:func:`solve`).
"""

from __future__ import annotations

from . import _moved
from ._version import __version__ as __version__
from .evaluate import Score as Score
from .evaluate import is_feasible as is_feasible
from .evaluate import score as score
from .exceptions import InvalidInstanceError as InvalidInstanceError
from .exceptions import TaskingError as TaskingError
from .instance import EvaluationSet as EvaluationSet
from .instance import Instance as Instance
from .io import read as read
from .io import read_evaluation as read_evaluation
from .io import read_instance as read_instance
from .io import read_plan as read_plan
from .io import write as write
from .plan import Plan as Plan

_moved.install()

__all__ = [
    "EvaluationSet",
    "Instance",
    "InvalidInstanceError",
    "Plan",
    "Score",
    "TaskingError",
    "__version__",
    "is_feasible",
    "read",
    "read_evaluation",
    "read_instance",
    "read_plan",
    "score",
    "write",
]


def __getattr__(name: str):  # lazy: solvers pull in pyomo/highs
    if name in ("solve", "Result"):
        from . import solvers

        return getattr(solvers, name)
    raise AttributeError(name)
