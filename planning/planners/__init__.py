"""Planners: each turns a ``PlanProblem`` into a ``PlanResult``; one registry names them.

A new method is one module with a ``plan(problem) -> PlanResult`` function and one line below.
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from planning.errors import BudgetExceeded, InvalidProblem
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


STEPPING_AT_REST = frozenset({lspb.NAME, time_optimal.NAME})
"""Methods whose laws step in acceleration where they start or stop at rest (a trapezoid's blend,
the time-optimal law's bang-bang): a zero acceleration stated there cannot be held, so it is
refused (omitted, the law chooses it); the methods that hold it are the others."""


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
    if method in STEPPING_AT_REST:
        _refuse_a_zero_acceleration_at_rest(problem, method)
    if problem.time_weight is not None and (method not in TIME_WEIGHTED
                                            or problem.duration is not None):
        why = (f"method {method} does not trade time against jerk: time_weight needs method "
               "min_jerk" if method not in TIME_WEIGHTED else
               "time_weight weighs the duration of a free min_jerk plan; with a duration given "
               "there is none to weigh")
        raise InvalidProblem(why, field="time_weight", value=problem.time_weight,
                             limit=sorted(TIME_WEIGHTED) if method not in TIME_WEIGHTED
                             else "no duration")
    started = time.perf_counter()
    try:
        return planner(problem)
    except BudgetExceeded as error:     # one form for every method: the time spent, the budget
        raise BudgetExceeded(error.message, field="budget_s",
                             value=time.perf_counter() - started,
                             limit=problem.budget_s) from None


def _refuse_a_zero_acceleration_at_rest(problem: PlanProblem, method: str) -> None:
    """``InvalidProblem`` for a stated zero ``start_acceleration`` at a start at rest or a stated
    zero ``end_acceleration`` (a non-zero one is each planner's own rule: held, or refused)."""
    b = problem.boundary
    holding = sorted(set(PLANNERS) - STEPPING_AT_REST)
    for end in ("start", "end"):
        acceleration = getattr(b, f"{end}_acceleration")
        if (not getattr(b, f"{end}_acceleration_given") or np.any(acceleration)
                or (end == "start" and np.any(b.start_velocity))):
            continue
        raise InvalidProblem(
            f"method {method} steps to its limits' acceleration where it "
            f"{'starts from' if end == 'start' else 'stops at'} rest, so a stated "
            f"{end}_acceleration (or {end}_rod_acceleration) of 0 cannot be held: omit it, or "
            f"use {', '.join(holding)} for a smooth {end}", field=f"{end}_acceleration",
            value=acceleration.tolist(), limit=holding)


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
