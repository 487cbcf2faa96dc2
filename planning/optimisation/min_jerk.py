"""Minimum-jerk planning with CasADi and Ipopt: the two entry points and their input checks.

- ``solve_joint_min_jerk``: through joint waypoints, with a boundary state at both ends.
- ``solve_path_min_jerk``: along a geometric path q(s), s in [0, 1], rest to rest.

Both minimise the integral of the squared joint jerk (summed over boom, stick, bucket) with every
cylinder's rod speed dL/dtheta * thetadot (by direction) and rod acceleration
|d2L/dtheta2 * thetadot^2 + dL/dtheta * thetaddot| within its limits (``RodLimits``: speed by
direction, acceleration, optional pump flow), the joints within their ranges.
``duration`` given: the least jerk in exactly that time, or ``Infeasible`` naming the shortest
feasible duration. ``duration`` None: the least ``time_weight * T + integral of jerk^2``.

Defaults, and why (Boreks 2201, default limits; DIG = (0, -90, -60) -> (20, -60, -20) deg, THREE
adds (-10, -100, -90) deg, SMALL = (0, -90, -60) -> (2, -88, -58) deg):

- ``time_weight`` 1e4 rad^2/s^6. DIG then takes 1.015 s (1.030 s with constant snap: the rod
  acceleration rows at the interval middles hold it back), against 1.009 s for the fastest plan
  the rods allow and 1.165 s for the quintic planner; THREE 2.156 s (fastest 2.131 s, quintic
  2.837 s): close to the fastest, without paying for the last fraction of a percent in jerk
  (DIG: 788 against 954 rad^2/s^5). SMALL takes 0.332 s (fastest 0.261 s, quintic 0.299 s): for
  small moves the jerk term, not the rods, sets the pace. At 1e3 DIG is slower than the quintic
  planner (1.214 s); at 1e5 plans are practically the fastest, at 1.2 to 3.8 times the jerk.
- ``intervals_per_segment`` 24 for one segment (36 under a pump-flow limit), 12 from two on (joint;
  ``default_intervals_per_segment``): the plan is a C3 piecewise quartic,
  constant snap on each interval (``joint_problem``), and rest to rest its jerk integral is
  0.005 % above the exact quintic's at 12 (8: 0.024 %, 24: 0.0003 %: about 1 / n^4). Where a
  rod limit binds, 12 were not enough: DIG at 1.03 / 1.08 s was 1.2 / 0.8 % above a converged
  reference (24: 0.30 / 0.12 %), and its shortest 1.0264 s (24: 0.992 s; the reference plans
  1.00 s). The constant jerk on 24 intervals it
  replaces was 0.87 % above (about 5 / n^2), and 36 intervals (0.39 %) let the waypoints of the
  motion integrated from its start drift past 1e-9 rad: more intervals, more Ipopt rounding
  integrated; 12 quartics integrate it over half as many steps (3e-11 rad on the tests).
  ``intervals`` 24 (path, the planner's): the time law is a C3 piecewise quartic, constant s''''
  on each interval (``path_problem``), which converges much faster: the presets' objectives at 24
  intervals are within 0.04-0.30 % of a 200-interval reference (32: 0.13-0.24 %, at about 4/3 the
  solve time; ``tests/planning/optimisation/test_min_jerk_accuracy.py``).
- ``budget_s`` 10 s (the service's default plan budget): the call (the one-time solver build for
  a new problem structure, reported as ``build_time``, retries and a shortest-duration search
  included) must finish within it, else ``BudgetExceeded``. A build cannot be interrupted: a
  build that overruns is found out when it ends (the service kills a worker process that
  overruns its budget).

Solvers are built once per structure (machine, number of waypoints, intervals; for a path, the path
function object and its number of parameters) and reused across calls and threads.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from planning.errors import InvalidProblem
from planning.machine.model import Machine
from planning.optimisation import driver
from planning.optimisation.joint_problem import JointFormulation
from planning.optimisation.path_problem import PathFormulation
from planning.optimisation.result import MinJerkResult
from planning.paths.joint_paths import check_joint_waypoints
from planning.planners.boundary import check_boundary_state
from planning.planners.problem import MIN_JERK_WAYPOINTS, BoundaryState, RodLimits

DEFAULT_TIME_WEIGHT = 1e4
"""rad^2/s^6: weight of the duration against the integrated squared jerk (see the module doc)."""
DEFAULT_INTERVALS_PER_SEGMENT = 12
"""Constant-snap intervals per segment through many waypoints
(``default_intervals_per_segment``)."""
DEFAULT_JOINT_INTERVALS = 24
"""Intervals through joint waypoints shared by their segments, at least
``DEFAULT_INTERVALS_PER_SEGMENT`` per segment."""
DEFAULT_PUMP_INTERVALS = 36
"""Intervals of one segment under a pump-flow limit (``default_intervals_per_segment``)."""
DEFAULT_PATH_INTERVALS = 24
DEFAULT_BUDGET_S = 10.0
MIN_INTERVALS = 4
MAX_WAYPOINTS = MIN_JERK_WAYPOINTS      # (planning.planners.problem: the API's spec states it)


def default_intervals_per_segment(segments: int, pump_flow: bool = False) -> int:
    """Default constant-snap intervals per segment for ``segments`` segments: 24 for one, 12
    from two on. No solver is larger than two segments' were: its build, which cannot be
    interrupted and counts against a plan's budget, grows with the intervals (three waypoints at
    24 each ran past the 10 s budget on a loaded machine). One segment under a pump-flow limit
    gets 36, as many as three waypoints' solver has: a plan riding the pump limit converges
    slowly in n (F34's at 1.30 s: 6.3 % above a converged reference at 24, 2.6 % at 36; its
    shortest 1.2613 s against 1.2562 s, the reference's about 1.254 s)."""
    if pump_flow and segments == 1:
        return DEFAULT_PUMP_INTERVALS
    return max(DEFAULT_INTERVALS_PER_SEGMENT, DEFAULT_JOINT_INTERVALS // segments)


def _positive(value, name: str, allow_none: bool = False):
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)) \
            or not math.isfinite(value) or value <= 0:
        raise InvalidProblem(f"{name} must be a positive finite number, got {value!r}",
                             field=name, value=value)
    return float(value)


def _count(value, name: str, least: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
        raise InvalidProblem(f"{name} must be an integer of at least {least}, got {value!r}",
                             field=name, value=value, limit=least)
    return int(value)


def check_waypoint_count(count: int) -> None:
    """``InvalidProblem`` naming ``path.waypoints`` for more than ``MAX_WAYPOINTS`` of them."""
    if count > MAX_WAYPOINTS:
        raise InvalidProblem(f"min_jerk plans through at most {MAX_WAYPOINTS} joint waypoints, "
                             f"got {count}: split the motion, or use another method",
                             field="path.waypoints", value=count, limit=MAX_WAYPOINTS)


def _waypoints(machine: Machine, waypoints) -> np.ndarray:
    array = check_joint_waypoints(machine, waypoints)
    check_waypoint_count(array.shape[0])
    return array


def solve_joint_min_jerk(machine: Machine, waypoints, limits: RodLimits | None = None,
                         boundary: BoundaryState | None = None, duration: float | None = None, *,
                         time_weight: float = DEFAULT_TIME_WEIGHT,
                         intervals_per_segment: int | None = None,
                         budget_s: float = DEFAULT_BUDGET_S, load=None) -> MinJerkResult:
    """Minimum joint jerk through ``waypoints`` (M, 3) rad, visited in order.

    ``limits`` default to the machine's; ``boundary`` (joint velocity and acceleration at both
    ends) defaults to rest. ``duration`` (s) fixes T; None trades T against jerk at
    ``time_weight`` (rad^2/s^6). Each of the M - 1 segments gets ``intervals_per_segment``
    constant-snap intervals; the optimiser shares the time between segments.

    Raises ``InvalidProblem`` (malformed input), ``Unreachable`` (a waypoint outside a joint range),
    ``Infeasible`` (``limit`` = the shortest feasible duration, s), ``BudgetExceeded`` (past
    ``budget_s`` s of solving), ``SolverFailed``. At most ``MAX_WAYPOINTS`` waypoints.
    ``load``: (q, qd, qdd) (P, 3) each -> the rows of a planned load's dynamic limits at (u, x) =
    (0, 1) (``planning.constraints.motion_points``), held at the knots and interval middles
    (``frozen_rows``).
    """
    waypoints = _waypoints(machine, waypoints)
    limits = limits if limits is not None else RodLimits.of(machine)
    boundary = boundary if boundary is not None else BoundaryState()
    duration = _positive(duration, "duration", allow_none=True)
    time_weight = _positive(time_weight, "time_weight")
    budget_s = _positive(budget_s, "budget_s")
    n = (default_intervals_per_segment(waypoints.shape[0] - 1, limits.max_pump_flow is not None)
         if intervals_per_segment is None
         else _count(intervals_per_segment, "intervals_per_segment", MIN_INTERVALS))
    check_boundary_state(machine, waypoints, boundary, limits, driver.ACCEPTED_RATIO)
    formulation = JointFormulation(machine, waypoints, boundary, limits, n, load)
    return driver.solve(formulation, machine, duration, time_weight, budget_s)


def solve_path_min_jerk(machine: Machine, q_of_s: Callable, limits: RodLimits | None = None,
                        duration: float | None = None, *, parameters=None,
                        time_weight: float = DEFAULT_TIME_WEIGHT,
                        intervals: int = DEFAULT_PATH_INTERVALS,
                        budget_s: float = DEFAULT_BUDGET_S, load=None,
                        derivatives=None) -> MinJerkResult:
    """Minimum joint jerk along the path ``q_of_s``, rest to rest, s from 0 to 1.

    ``q_of_s(s)`` takes a CasADi SX scalar and returns the 3 joint angles (rad) as a CasADi
    expression (a (3,) SX, or a list of three); it must be differentiable three times (four for
    the rod rows). With ``parameters`` (a (P,) array) it is called ``q_of_s(s, p)`` with p a (P,)
    SX, and the built solver is reused for any parameter values: pass the same function object
    with new parameters to plan a new path of the same family without a rebuild (a new function
    object is a new structure). The time law s(t) has ``intervals`` constant-s'''' intervals (a
    C3 piecewise quartic, ``path_problem``).
    Other arguments and errors as ``solve_joint_min_jerk``; ``Unreachable`` if the path leaves a
    joint range. ``load``: s (M,) -> the rows of a planned load's dynamic limits along the path
    (``planning.constraints``), held at the knots and interval middles (``frozen_rows``).
    ``derivatives``: s (M,) -> (q, dq/ds, d2q/ds2, d3q/ds3) (M, 3) each of the same path
    evaluated numerically (numpy), for the motion returned and its checks; by default the
    CasADi expression's, evaluated point by point.
    """
    if not callable(q_of_s):
        raise InvalidProblem("q_of_s must be callable", field="path")
    parameters = np.zeros(0) if parameters is None else np.asarray(parameters, dtype=float).ravel()
    if not np.all(np.isfinite(parameters)):
        raise InvalidProblem("path parameters must be finite", field="path.parameters")
    limits = limits if limits is not None else RodLimits.of(machine)
    duration = _positive(duration, "duration", allow_none=True)
    time_weight = _positive(time_weight, "time_weight")
    budget_s = _positive(budget_s, "budget_s")
    n = _count(intervals, "intervals", MIN_INTERVALS)
    formulation = PathFormulation(machine, q_of_s, parameters, limits, n, load, derivatives)
    formulation.check_path()
    return driver.solve(formulation, machine, duration, time_weight, budget_s)
