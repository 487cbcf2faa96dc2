"""Planners: each turns a ``PlanProblem`` into a ``PlanResult``; one registry names them.

A new method is one module with a ``plan(problem) -> PlanResult`` function and one line below.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from planning.errors import InvalidProblem
from planning.planners import jerk_limited, lspb, min_jerk, quintic, time_optimal
from planning.planners.problem import PlanProblem, PlanResult

Planner = Callable[[PlanProblem], PlanResult]

PLANNERS: dict[str, Planner] = {
    quintic.NAME: quintic.plan,
    lspb.NAME: lspb.plan,
    time_optimal.NAME: time_optimal.plan,
    min_jerk.NAME: min_jerk.plan,
    jerk_limited.NAME: jerk_limited.plan,
}


JERK_BOUNDING = frozenset({jerk_limited.NAME})
"""Methods that bound rod jerk and take a start jerk; the others refuse both."""
TIME_WEIGHTED = frozenset({min_jerk.NAME})
"""Methods whose free duration trades a ``time_weight`` against the jerk; the others refuse it,
and so do they with a ``duration`` given (no duration left to weigh)."""


def plan(problem: PlanProblem, method: str) -> PlanResult:
    """Plan ``problem`` with the named method; ``InvalidProblem`` for an unknown name, and for a
    jerk limit, start jerk or time weight given to a method that cannot honour them."""
    try:
        planner = PLANNERS[method]
    except KeyError:
        raise InvalidProblem(f"unknown method '{method}'; known: {sorted(PLANNERS)}",
                             field="method", value=method, limit=sorted(PLANNERS)) from None
    if method not in JERK_BOUNDING:
        _refuse_jerk_inputs(problem, method)
    if problem.time_weight is not None and (method not in TIME_WEIGHTED
                                            or problem.duration is not None):
        why = (f"method {method} does not trade time against jerk: time_weight needs method "
               "min_jerk" if method not in TIME_WEIGHTED else
               "time_weight weighs the duration of a free min_jerk plan; with a duration given "
               "there is none to weigh")
        raise InvalidProblem(why, field="time_weight", value=problem.time_weight,
                             limit=sorted(TIME_WEIGHTED) if method not in TIME_WEIGHTED
                             else "no duration")
    return planner(problem)


def _refuse_jerk_inputs(problem: PlanProblem, method: str) -> None:
    limits = problem.limits.max_jerk
    if limits is not None and np.any(limits != problem.machine.max_jerks):
        raise InvalidProblem(f"method {method} does not bound rod jerk: limits.max_jerk needs "
                             f"method jerk_limited", field="limits.max_jerk",
                             value=limits.tolist(), limit=sorted(JERK_BOUNDING))
    if problem.boundary.start_jerk is not None and np.any(problem.boundary.start_jerk):
        raise InvalidProblem(f"method {method} cannot start at a given jerk: start_jerk needs "
                             f"method jerk_limited", field="start_jerk",
                             value=problem.boundary.start_jerk.tolist(),
                             limit=sorted(JERK_BOUNDING))
