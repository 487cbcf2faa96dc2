"""The planning error tree.

Every error names what failed: ``field`` is the input it concerns (a dotted path such as
``path.waypoints.2`` or ``duration``), ``value`` the offending value and ``limit`` the bound it broke
(the shortest feasible duration, a stroke end, a reachable radius...). The service maps each class to
one HTTP status in one place.
"""

from __future__ import annotations

from typing import Any


class PlanningError(Exception):
    """Base class: a request the library cannot fulfil, with a message for a person."""

    def __init__(self, message: str, *, field: str | None = None, value: Any = None,
                 limit: Any = None, details: list | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.field = field
        self.value = value
        self.limit = limit
        self.details = details or []     # further facts, each a dict with at least "field"

    def __reduce__(self):
        # Keyword arguments survive pickling (errors cross from worker processes).
        return _rebuild, (type(self), self.message, self.field, self.value, self.limit,
                          self.details)


def _rebuild(cls, message, field, value, limit, details=None) -> PlanningError:
    return cls(message, field=field, value=value, limit=limit, details=details)


class NotFound(PlanningError):
    """A named thing (machine, preset) that does not exist."""


class UnknownMachine(NotFound):
    """No machine model with the requested id."""


class InvalidModel(PlanningError):
    """A machine data file that does not describe a working machine."""


class InvalidProblem(PlanningError):
    """A request that is malformed in a way the schema cannot see (duplicate waypoints...)."""


class Unreachable(PlanningError):
    """A pose or path outside the workspace, a joint range or a cylinder stroke."""


class Infeasible(PlanningError):
    """A well-formed problem with no solution under the limits (e.g. a duration too short)."""


class SolverFailed(PlanningError):
    """An optimiser that stopped without a usable solution."""


class BudgetExceeded(PlanningError):
    """Work stopped because it ran past its time budget."""
