"""The few typed errors of tasking_opt.

Every check of user input raises one of these, with a message that names the
file (when there is one), the field and the problem, so that the CLI can print
a single ``error: ...`` line.
"""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "InvalidFileError",
    "InvalidInstanceError",
    "InvalidPlanError",
    "InvalidScenarioError",
    "SolverError",
    "TaskingError",
]


class TaskingError(Exception):
    """Base class of every error this package raises on purpose."""


class InvalidInstanceError(TaskingError, ValueError):
    """Instance, evaluation set or plan data that break a rule of the format.

    Parameters
    ----------
    field
        The field (array or header key) at fault, e.g. ``"collects.start"``.
    problem
        What is wrong with it, as a short phrase.
    file
        The file it came from, if any.
    """

    def __init__(
        self, field: str, problem: str, file: str | Path | None = None
    ) -> None:
        self.field = field
        self.problem = problem
        self.file = None if file is None else str(file)
        where = f"{self.file}: " if self.file else ""
        super().__init__(f"{where}{field}: {problem}")

    def with_file(self, file: str | Path) -> InvalidInstanceError:
        """The same error, naming ``file``."""
        return type(self)(self.field, self.problem, file)


class InvalidFileError(InvalidInstanceError):
    """A file that cannot be read as the container it claims to be."""


class InvalidPlanError(InvalidInstanceError):
    """A plan file or plan object that is malformed (not merely infeasible)."""


class InvalidScenarioError(TaskingError, ValueError):
    """A scenario (TOML) or target file with a wrong or missing setting."""


class SolverError(TaskingError, ValueError):
    """An unknown solver, a bad option or a backend that failed."""
