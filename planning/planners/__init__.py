"""Planners: each turns a ``PlanProblem`` into a ``PlanResult``; one registry names them.

A new method is one module with a ``plan(problem) -> PlanResult`` function and one line below.
"""

from __future__ import annotations

from typing import Callable

from planning.errors import InvalidProblem
from planning.planners import lspb, min_jerk, quintic, time_optimal
from planning.planners.problem import PlanProblem, PlanResult

Planner = Callable[[PlanProblem], PlanResult]

PLANNERS: dict[str, Planner] = {
    quintic.NAME: quintic.plan,
    lspb.NAME: lspb.plan,
    time_optimal.NAME: time_optimal.plan,
    min_jerk.NAME: min_jerk.plan,
}


def plan(problem: PlanProblem, method: str) -> PlanResult:
    """Plan ``problem`` with the named method; ``InvalidProblem`` for an unknown name."""
    try:
        planner = PLANNERS[method]
    except KeyError:
        raise InvalidProblem(f"unknown method '{method}'; known: {sorted(PLANNERS)}",
                             field="method", value=method, limit=sorted(PLANNERS)) from None
    return planner(problem)
