"""Linear segments with parabolic blends (LSPB): the shortest trapezoid in the path parameter.

On a Cartesian path the trapezoid is in s along the exact path; on joint waypoints each segment is
the straight joint-space line between two waypoints with a trapezoid in s, which is each joint's
trapezoid synchronised to start and finish together; the motion stops at every waypoint.

With the rod coefficients of ``PathCoefficients`` (rod velocity c1 s', rod acceleration
c2 s'^2 + c1 s''), a trapezoid of cruise rate v (1/s) and blend acceleration a (1/s^2) whose blends
end at s = x = v^2 / (2 a) has three phases, and each limit counts only where it can bind:

- accelerating, s in [0, x]: s'^2 = 2 a s, s'' = a; rod velocity c1 sqrt(2 a s), rod acceleration
  a (2 c2 s + c1);
- cruising, s in [x, 1 - x]: s' = v = sqrt(2 a x), s'' = 0; rod velocity c1 v, acceleration c2 v^2;
- braking, s in [1 - x, 1]: s'^2 = 2 a (1 - s), s'' = -a; acceleration a (2 c2 (1 - s) - c1).

For a given x every limit (rod speed by direction, pump flow, rod acceleration) is a bound a <= ...
on the blend acceleration, and the duration 1/v + v/a = (1/sqrt(2 x) + sqrt(2 x)) / sqrt(a) falls
as a grows, so the search is over x alone: the largest a for every x of a grid at once (prefix,
suffix and middle-out minima of per-point bounds), the best x, then the same on a grid refined
around it, twice. The trapezoid's shape is then fixed (blend fraction of the duration
2 x / (1 + 2 x), whatever a), and its duration is set from its peaks in time at 1 s
(``unit_peaks``; rates scale as 1/T, accelerations as 1/T^2), so no limit is crossed between grid
points.

The motion starts and ends at rest with the blend acceleration (a trapezoid's acceleration
steps): boundary velocities or accelerations are refused, not ignored.
"""

from __future__ import annotations

import math

import numpy as np

from planning.errors import Infeasible, InvalidProblem
from planning.interpolation.time_laws import TrapezoidLaw
from planning.paths.joint_paths import checked_tip_following_path, straight_joint_path
from planning.machine.model import JOINTS
from planning.planners.diagnostics import PlanDiagnostics, TrapezoidRates
from planning.planners.path_following import (MARGIN, Segment, full_coefficients,
                                              path_coefficients, plan_segments, unit_peaks)
from planning.planners.problem import JointPath, PlanProblem, PlanResult
from planning.planners.quintic import validate_joint_waypoints
from planning.planners.sampling import shortest_by_scaling

NAME = "lspb"
SEARCH_POINTS = 1001
"""Grid points in s for the first round of the blend search (odd: symmetric about s = 1/2)."""
REFINE_POINTS = 64
"""Points added between the best blend end's neighbours (and at their mirror images) per round."""
REFINE_ROUNDS = 2
"""Rounds of refinement: the blend end is found to 1/1000 / 63^2 of s, about 2.5e-7."""


def _row_min(values: np.ndarray) -> np.ndarray:
    """``np.min(values, axis=1)`` of (N, 3) values, the same numbers, several times faster."""
    return np.minimum(np.minimum(values[:, 0], values[:, 1]), values[:, 2])


def _row_sum(values: np.ndarray) -> np.ndarray:
    """``np.sum(values, axis=1)`` of (N, 3) values, added in the same order."""
    return values[:, 0] + values[:, 1] + values[:, 2]


def largest_accelerations(limits, s: np.ndarray, velocity: np.ndarray,
                          curvature: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(x, a): blend ends x (the grid points in (0, 1/2]) and the largest blend acceleration a
    (1/s^2) a trapezoid ending its blends there may have, at every point of the grid.

    ``s`` (N,) is a grid of [0, 1] symmetric about 1/2 (N odd; s[i] + s[N-1-i] = 1), ``velocity``
    and ``curvature`` (N, 3) the rod coefficients c1, c2 on it. 0 where no acceleration is allowed.
    """
    n = s.size
    middle = n // 2
    extending = velocity >= 0
    speed_limit = np.where(extending, limits.max_extend_speed, limits.max_retract_speed)
    rate = np.abs(velocity)
    with np.errstate(divide="ignore", invalid="ignore"):
        # the largest s' each point allows: rod speeds by direction and the pump flow
        ceiling = _row_min(speed_limit / rate)
        if limits.max_pump_flow is not None:
            area = np.where(extending, limits.piston_area, limits.annulus_area)
            ceiling = np.minimum(ceiling, limits.max_pump_flow / _row_sum(area * rate))
        square = ceiling * ceiling
        # accelerating at s (s'^2 = 2 a s, s'' = a), braking at s (s'^2 = 2 a (1 - s), s'' = -a)
        rising = np.minimum(square / (2.0 * s),
                            _row_min(limits.max_acceleration
                                     / np.abs(2.0 * curvature * s[:, None] + velocity)))
        falling = np.minimum(square / (2.0 * (1.0 - s)),
                             _row_min(limits.max_acceleration
                                      / np.abs(2.0 * curvature * (1.0 - s[:, None]) - velocity)))
        # cruising at s with v^2 = 2 a x: x a <= cruise[s]
        cruise = 0.5 * np.minimum(square, _row_min(limits.max_acceleration / np.abs(curvature)))
    k = np.arange(1, middle + 1)
    rise = np.minimum.accumulate(rising)[k]                       # s[0..k]
    fall = np.minimum.accumulate(falling[::-1])[k]                # s[n-1-k..n-1]
    pair = np.minimum(cruise[:middle + 1], cruise[::-1][:middle + 1])
    between = np.minimum.accumulate(pair[::-1])[::-1][k]          # s[k..n-1-k]
    x = s[k]
    a = np.minimum(np.minimum(rise, fall), between / x)
    return x, np.where(np.isfinite(a), a, 0.0)    # unbounded: the path moves no rod


def _trapezoid_durations(x: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Durations (s) of trapezoids with blend ends x and blend accelerations a; inf for a = 0."""
    with np.errstate(divide="ignore"):
        root = np.sqrt(2.0 * x)
        return np.where(a > 0, (1.0 / root + root) / np.sqrt(a), np.inf)


def _symmetric(points: np.ndarray) -> np.ndarray:
    """Points of (0, 1/2) and their mirror images 1 - p."""
    return np.concatenate([points, 1.0 - points])


def best_blend_end(problem: PlanProblem, path) -> float:
    """The blend end x in (0, 1/2] in s of the shortest trapezoid along ``path`` (1/2: a
    triangle)."""
    k = path_coefficients(problem, path, SEARCH_POINTS)
    s, velocity, curvature = k.s, k.velocity, k.curvature
    full = None
    for round_ in range(REFINE_ROUNDS + 1):
        x, a = largest_accelerations(problem.limits, s, velocity, curvature)
        durations = _trapezoid_durations(x, a)
        i = int(np.argmin(durations))
        if not math.isfinite(durations[i]):
            raise Infeasible("the path does not move any cylinder", field="path")
        if round_ == REFINE_ROUNDS:
            return float(x[i])
        low, high = (x[i - 1] if i > 0 else s[0]), x[min(i + 1, x.size - 1)]
        added = np.linspace(low, high, REFINE_POINTS + 2)[1:-1]
        added = _symmetric(added[added < 0.5])
        if full is None:
            full = full_coefficients(problem.machine, path)
        extra_velocity, extra_curvature = full.at(added)
        order = np.argsort(np.concatenate([s, added]), kind="stable")
        s = np.concatenate([s, added])[order]
        velocity = np.concatenate([velocity, extra_velocity])[order]
        curvature = np.concatenate([curvature, extra_curvature])[order]


def _fastest(problem: PlanProblem, path, tip_path=None) -> tuple[Segment, TrapezoidRates]:
    """The shortest trapezoid along ``path`` as a segment, and its rates."""
    x = best_blend_end(problem, path)
    law = TrapezoidLaw(2.0 * x / (1.0 + 2.0 * x))
    peaks = unit_peaks(problem, path, law)
    shortest = shortest_by_scaling(peaks, problem.limits, MARGIN)
    cruise = 1.0 / (shortest * (1.0 - law.blend))           # ds/dt, 1/s
    rates = TrapezoidRates(cruise_rate=cruise, blend_acceleration=cruise / (law.blend * shortest),
                           blend_end=x, blend_fraction=law.blend)
    return Segment(path, law, shortest, peaks, tip_path), rates


def fastest_trapezoid(problem: PlanProblem, path) -> tuple[TrapezoidLaw, float, TrapezoidRates]:
    """(law, shortest duration s, the trapezoid's rates) for one segment."""
    segment, rates = _fastest(problem, path)
    return segment.law, segment.shortest, rates


def _refuse_boundary_rates(problem: PlanProblem) -> None:
    """LSPB starts and ends at rest, its acceleration stepping to the blend's: a boundary velocity
    or acceleration other than zero cannot be honoured."""
    b = problem.boundary
    for name in ("start_velocity", "start_acceleration", "end_velocity", "end_acceleration"):
        value = np.asarray(getattr(b, name), dtype=float)
        if np.any(value != 0):
            j = int(np.argmax(value != 0))
            raise InvalidProblem(
                f"{name}.{JOINTS[j]} = {value[j]}: LSPB plans start and end at rest, with a step "
                f"in acceleration; for boundary velocities or accelerations use quintic or "
                f"min_jerk", field=f"{name}.{JOINTS[j]}", value=float(value[j]), limit=0.0)


def plan(problem: PlanProblem) -> PlanResult:
    """LSPB plan along ``problem.path`` (joint waypoints or a Cartesian path)."""
    _refuse_boundary_rates(problem)
    if isinstance(problem.path, JointPath):
        validate_joint_waypoints(problem)
        waypoints = problem.path.waypoints
        paths = [(straight_joint_path(problem.machine, waypoints[i], waypoints[i + 1]), None)
                 for i in range(len(waypoints) - 1)]
    else:
        paths = []
        for tip_path in problem.path.segments:
            path = checked_tip_following_path(problem.machine, tip_path)
            paths.append((path, tip_path))
    segments, rates = [], []
    for path, tip_path in paths:
        segment, trapezoid = _fastest(problem, path, tip_path)
        segments.append(segment)
        rates.append(trapezoid)
    return plan_segments(problem, NAME, segments, PlanDiagnostics(trapezoids=tuple(rates)))
