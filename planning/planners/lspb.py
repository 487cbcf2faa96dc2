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

import dataclasses
import math

import numpy as np

from planning.errors import Infeasible, InvalidProblem
from planning.interpolation.time_laws import TrapezoidLaw
from planning.paths.joint_paths import checked_tip_following_path, straight_joint_path
from planning.machine.model import JOINTS
from planning.constraints import PathPoints, path_forces, planned_limits, rows_at
from planning.planners.diagnostics import PlanDiagnostics, TrapezoidRates
from planning.planners.load_limits import load_stretch
from planning.planners.path_following import (GRID_MARGIN, MARGIN, Segment, dense_times,
                                              full_coefficients, path_coefficients,
                                              plan_segments, unit_peaks)
from planning.planners.problem import JointPath, PlanProblem, PlanResult
from planning.planners.quintic import validate_joint_waypoints
from planning.planners.boundary import START_HOLD, forwards_from_rest, path_rates
from planning.planners.sampling import limit_ratio, shortest_by_scaling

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


ROUND_OFF_ACCELERATION = 1e-9
"""A start path acceleration below this times s'^2 is a cruise (a previous plan's samples carry
round-off of ~1e-16)."""
MOVING_TIGHTENING = (1e-9, 1e-6, 1e-4, 1e-3, 1e-2, 3e-2, 1e-1)
"""Relative tightenings of the limits in the moving-start search, tried in turn until the exact
peaks of its trapezoid are within the limits (a grid search can cross them between points)."""


def _refuse_boundary_rates(problem: PlanProblem, moving_start: bool) -> None:
    """LSPB ends at rest: an end velocity or acceleration other than zero cannot be honoured. (A
    moving start, or a start acceleration at rest, is planned by ``moving_trapezoid``.)"""
    b = problem.boundary
    names = ["end_velocity", "end_acceleration"]
    if not moving_start:
        names.insert(0, "start_acceleration")
    for name in names:
        value = np.asarray(getattr(b, name), dtype=float)
        if np.any(value != 0):
            j = int(np.argmax(value != 0))
            raise InvalidProblem(
                f"{name}.{JOINTS[j]} = {value[j]}: LSPB plans end at rest and start either at "
                f"rest (with a step in acceleration) or from a moving start_velocity along the "
                f"path; for this boundary state use quintic or min_jerk",
                field=f"{name}.{JOINTS[j]}", value=float(value[j]), limit=0.0)


def moving_trapezoid(problem: PlanProblem, path, rate: float, acceleration: float,
                     tip_path=None) -> tuple[Segment, TrapezoidRates]:
    """The shortest trapezoid along ``path`` from path rate s' = ``rate`` > 0 (1/s) with the
    first phase at s'' = ``acceleration`` (1/s^2; 0: it cruises first), to rest at s = 1.

    Three phases in s: s'^2 = rate^2 + 2 acceleration s up to x (the cruise rate v), cruise at
    v up to y, brake at -a to rest (s'^2 = 2 a (1 - s), a = v^2 / (2 (1 - y))). Each limit
    counts where it can bind: on a grid of s, the first phase is fixed by the start, the cruise
    rate bounds v^2 over [x, y], and the brake's rows bound a over [y, 1]; for each x of the grid
    the latest feasible y is the best (the duration falls as y grows), refined between grid
    points by bisection. The exact peaks of the trapezoid found then decide: if the grid missed
    a peak, the search is repeated with the limits tightened (``MOVING_TIGHTENING``)."""
    from planning.planners.time_optimal import ConstantAccelerationLaw

    full = full_coefficients(problem.machine, path)
    for tightening in MOVING_TIGHTENING:
        x, y, v = _moving_search(problem, path, full, rate, acceleration, 1.0 - tightening)
        grid, rates = [0.0], [rate]
        for point, value in ((x, v), (y, v)):
            if point > grid[-1]:
                grid.append(point)
                rates.append(value)
        grid.append(1.0)
        rates.append(0.0)
        law = ConstantAccelerationLaw(np.array(grid), np.array(rates))
        peaks = unit_peaks(problem, path, law)
        ratio, _ = limit_ratio(peaks.scaled(law.duration), problem.limits)
        dynamic = load_stretch(problem, path, law, full, dense_times(law), tip_path)
        if ratio <= 1.0 + MARGIN and dynamic * (1.0 + GRID_MARGIN) <= law.duration:
            break
    else:
        raise Infeasible("no trapezoid from this start_velocity keeps the rod limits along the "
                         "path", field="start_velocity")
    rates = TrapezoidRates(cruise_rate=v, blend_acceleration=acceleration, blend_end=x,
                           blend_fraction=law.starts[1] if law.starts.size > 2 else 0.0,
                           start_rate=rate, brake_start=y,
                           brake_acceleration=v * v / (2.0 * (1.0 - y)) if y < 1.0 else 0.0)
    return Segment(path, law, law.duration, peaks, tip_path, moving=True,
                   load_stretch=dynamic), rates


def _moving_bounds(problem, path, s, c1, c2, v0: float, a1: float, factor: float):
    """At points s (M,) of ``path`` with rod coefficients c1, c2: whether the first phase
    (u = a1, x = v0^2 + 2 a1 s) keeps every planned limit's rows (``planning.constraints``,
    bounds times ``factor``), and the range [low, high] of v^2 a cruise (u = 0, x = v^2) and of
    a a brake (u = -a, x = 2 a (1 - s)) may have there (M,) each."""
    forces = None
    constraints = planned_limits(problem)
    if len(constraints) > 3:
        forces = path_forces(problem.machine, path, problem.load, s)
    rows = rows_at(constraints, PathPoints(c1, c2, forces))
    a, b, bound = rows.a, rows.b, rows.bound * np.where(rows.bound > 0, factor, 1.0)
    x = v0 * v0 + 2.0 * a1 * s
    moves = (x > 0) | ((x == 0) & (a1 > 0))    # at rest only where it starts accelerating
    first = moves & np.all(a * a1 + b * x[:, None] <= bound, axis=1)

    def interval(k):
        """[low, high] of z with k z <= bound on every row (high < low: none)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = bound / k
        high = np.min(np.where(k > 0, ratio, np.inf), axis=1)
        low = np.max(np.where(k < 0, ratio, 0.0), axis=1)
        impossible = np.any((k == 0) & (bound < 0), axis=1)
        return low, np.where(impossible, -np.inf, high)

    cruise = interval(b)
    brake = interval(2.0 * b * (1.0 - s)[:, None] - a)
    return first, cruise, brake


def _moving_search(problem, path, full, v0: float, a1: float, factor: float):
    """(x, y, v) of the shortest moving-start trapezoid (``moving_trapezoid``) on the grid of the
    path's coefficients ``full``, every planned limit's rows times ``factor``."""
    s = full.s
    first_ok, (cruise_low, cruise_high), (brake_low, brake_high) = _moving_bounds(
        problem, path, s, full.velocity, full.curvature, v0, a1, factor)
    if not first_ok[0]:
        raise Infeasible("the start_velocity and start_acceleration alone break a limit at the "
                         "start of the path", field="start_velocity")
    fail = int(np.argmin(first_ok)) if not first_ok.all() else s.size
    # the first phase ends at x: held START_HOLD at least, within the grid points it keeps
    hold = v0 * START_HOLD + 0.5 * a1 * START_HOLD**2
    kept = s[:fail]
    x = np.array([0.0]) if a1 == 0.0 else np.concatenate([[hold], kept[kept > hold]])
    if a1 != 0.0 and hold > kept[-1]:
        raise Infeasible(f"the start_acceleration cannot be held along the path for "
                         f"{START_HOLD * 1e3:g} ms without breaking a limit",
                         field="start_acceleration")
    v2 = v0 * v0 + 2.0 * a1 * x
    ends = np.searchsorted(s, x)               # the first grid point at or after each x
    # the latest brake start y >= x for each x: the cruise's v^2 within its range on [x, y],
    # and the brake from y, a = v^2 / (2 (1 - y)), within the brake's range on [y, 1]
    room = 2.0 * (1.0 - s)
    reach_high = room * np.minimum.accumulate(brake_high[::-1])[::-1]
    reach_low = room * np.maximum.accumulate(brake_low[::-1])[::-1]
    n = s.size
    index = np.arange(n)
    after = index[None, :] >= ends[:, None]
    ok = after & (reach_high[None, :] >= v2[:, None]) & (reach_low[None, :] <= v2[:, None])
    broken = after & ((cruise_high[None, :] < v2[:, None]) | (cruise_low[None, :] > v2[:, None]))
    first_break = np.where(broken.any(axis=1), np.argmax(broken, axis=1), n)
    ok &= index[None, :] < first_break[:, None]
    has = ok.any(axis=1)
    if not has.any():
        raise Infeasible("no trapezoid from this start_velocity keeps the limits along the "
                         "path: it cannot brake to rest by the path's end",
                         field="start_velocity")
    latest = n - 1 - np.argmax(ok[:, ::-1], axis=1)
    v = np.sqrt(v2)
    y = np.maximum(s[latest], x)
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = np.where(a1 != 0.0, (v - v0) / (a1 if a1 != 0.0 else 1.0), 0.0)
        durations = np.where(has, t1 + (2.0 - x - y) / v, np.inf)
    best = int(np.argmin(durations))
    m = int(latest[best])
    vb, xb, yb = float(v[best]), float(x[best]), float(y[best])
    if m + 1 < n:                       # refine y between grid points, on nested grids
        yb = _latest_brake(problem, path, full, v0, a1, factor, vb, yb, float(s[m + 1]),
                           brake_low[m + 1:].max(), brake_high[m + 1:].min())
    return xb, yb, vb


REFINE_POINTS = 64
"""Points of each nested grid on which the latest brake start is refined between two points of
the path's grid (one evaluation of the rows per grid, not one per point)."""
REFINE_ROUNDS = 5
"""Nested grids: the brake start to 65^-5 (about 1e-9) of the path grid's spacing."""


def _latest_brake(problem, path, full, v0: float, a1: float, factor: float, v: float,
                  low: float, high: float, brake_low_after: float,
                  brake_high_after: float) -> float:
    """The latest brake start y in [low, high) from which the cruise at ``v`` (1/s) and the brake
    to rest keep the rows (``_moving_bounds``), ``low`` keeping them and ``high`` not; the brake's
    range beyond ``high`` is [``brake_low_after``, ``brake_high_after``]. Each round looks at
    ``REFINE_POINTS`` points strictly between low and high and keeps the last of the run that
    keeps the rows from low."""
    for _ in range(REFINE_ROUNDS):
        points = low + (high - low) * np.arange(1, REFINE_POINTS + 1) / (REFINE_POINTS + 1)
        c1, c2 = full.at(points)
        _, (c_low, c_high), (b_low, b_high) = _moving_bounds(problem, path, points, c1, c2, v0,
                                                             a1, factor)
        a = v * v / (2.0 * (1.0 - points))
        keeps = ((np.minimum(b_high, brake_high_after) >= a)
                 & (np.maximum(b_low, brake_low_after) <= a)
                 & (c_low <= v * v) & (v * v <= c_high))
        first_broken = int(np.argmin(keeps)) if not keeps.all() else REFINE_POINTS
        if first_broken > 0:
            low = float(points[first_broken - 1])
        if first_broken < REFINE_POINTS:
            high = float(points[first_broken])
    return low


def plan(problem: PlanProblem) -> PlanResult:
    """LSPB plan along ``problem.path`` (joint waypoints or a Cartesian path); from a moving
    start, the first segment is the shortest trapezoid from its path rate
    (``moving_trapezoid``)."""
    b = problem.boundary
    # a start acceleration at rest is a moving start too: its first blend is at that rate
    moving = bool(np.any(np.asarray(b.start_velocity, dtype=float) != 0)
                  or np.any(np.asarray(b.start_acceleration, dtype=float) != 0))
    _refuse_boundary_rates(problem, moving)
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
    for k, (path, tip_path) in enumerate(paths):
        if moving and k == 0:
            rate, acceleration, _ = path_rates(path, 0.0, b.start_velocity, b.start_acceleration)
            if abs(acceleration) <= ROUND_OFF_ACCELERATION * rate * rate:
                acceleration = 0.0          # a cruising state, printed with round-off
            if rate == 0.0:
                forwards_from_rest(acceleration, b.start_acceleration)
            segment, trapezoid = moving_trapezoid(problem, path, rate, acceleration, tip_path)
        else:
            segment, trapezoid = _fastest(problem, path, tip_path)
        segments.append(segment)
        rates.append(trapezoid)
    if moving and problem.duration is not None:
        shortest = sum(segment.shortest for segment in segments)
        if abs(problem.duration - shortest) > 1e-9 * shortest:
            raise InvalidProblem(
                f"LSPB plans from a moving start are the shortest only ({shortest:.6f} s here): "
                "omit duration (stretching the plan in time would change the start velocity)",
                field="duration", value=problem.duration, limit=shortest)
        problem = dataclasses.replace(problem, duration=None)
    return plan_segments(problem, NAME, segments, PlanDiagnostics(trapezoids=tuple(rates)))
