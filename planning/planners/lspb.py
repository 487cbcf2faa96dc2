"""Linear segments with parabolic blends (LSPB): a trapezoid in the path parameter.

On a Cartesian path the trapezoid is in s along the exact path; on joint waypoints each segment is
the straight joint-space line between two waypoints with a trapezoid in s, which is each joint's
trapezoid synchronised to start and finish together; the motion stops at every waypoint.

Cruise rate v (1/s) and blend acceleration a (1/s^2) are the largest the limits allow along the
whole segment. With the rod coefficients of ``PathCoefficients`` (rod velocity c1 s', rod
acceleration c2 s'^2 + c1 s''), the trapezoid has s'^2 = 2 a s and s'' = a while accelerating,
s' = v cruising, s'^2 = 2 a (1 - s) and s'' = -a braking; every rod must keep |c1| s' <= v_max and
|c2 s'^2 + c1 s''| <= a_max at every s of a dense grid. For each v the largest such a is found by
bisection (the duration 1/v + v/a falls as a grows), and v is chosen to minimise the duration
(a grid of rates evaluated at once, narrowed around its best point).
"""

from __future__ import annotations

import math

import numpy as np

from planning.errors import Infeasible
from planning.interpolation.time_laws import TrapezoidLaw
from planning.paths.joint_paths import StraightJointPath, checked_tip_following_path
from planning.planners.path_following import (MARGIN, Segment, path_coefficients, plan_segments,
                                              unit_peaks)
from planning.planners.problem import JointPath, PlanProblem, PlanResult
from planning.planners.quintic import validate_joint_waypoints

NAME = "lspb"
SEARCH_POINTS = 1001
"""Grid points in s for the (v, a) search (odd: symmetric about s = 1/2); the final plan is
checked on a denser grid."""


def _row_min(values: np.ndarray) -> np.ndarray:
    """``np.min(values, axis=1)`` of (N, 3) values, the same numbers, several times faster."""
    return np.minimum(np.minimum(values[:, 0], values[:, 1]), values[:, 2])


def _row_sum(values: np.ndarray) -> np.ndarray:
    """``np.sum(values, axis=1)`` of (N, 3) values, added in the same order."""
    return values[:, 0] + values[:, 1] + values[:, 2]


class _Trapezoids:
    """The largest blend acceleration for a cruise rate, along one path under the rod limits.

    With v no higher than ``top_rate`` every cruising point is within the limits (rod speeds by
    direction, pump flow, and the rod acceleration c2 v^2 of the path's curvature), and while
    accelerating s'^2 = 2 a s < v^2 keeps the rod speeds within theirs too; what remains is the rod
    acceleration a |2 c2 s + c1| <= a_max for s below the blend end x = v^2 / (2 a), and
    a |2 c2 (1 - s) - c1| <= a_max above 1 - x. For x in each grid interval [s_k, s_k+1) that is
    one bound on a (prefix and suffix minima over the grid, with the interval's far end standing
    in for x itself), so the largest a follows for all intervals at once.
    """

    def __init__(self, problem: PlanProblem, path) -> None:
        k = path_coefficients(problem, path, SEARCH_POINTS)
        s = k.s[:, None]
        limits = problem.limits
        extending = k.velocity >= 0
        speed_limit = np.where(extending, limits.max_extend_speed,
                               limits.max_retract_speed) * (1.0 - MARGIN)
        acc_limit = limits.max_acceleration * (1.0 - MARGIN)
        rate = np.abs(k.velocity)
        with np.errstate(divide="ignore"):
            bounds = [np.min(speed_limit / rate), np.min(np.sqrt(acc_limit / np.abs(k.curvature)))]
            if limits.max_pump_flow is not None:
                area = np.where(extending, limits.piston_area, limits.annulus_area)
                flow_per_rate = _row_sum(area * rate)
                bounds.append(np.min(limits.max_pump_flow * (1.0 - MARGIN) / flow_per_rate))
            self.top_rate = float(min(bounds))
            rising = _row_min(acc_limit / np.abs(2 * k.curvature * s + k.velocity))
            falling = _row_min(acc_limit / np.abs(2 * k.curvature * (1 - s) - k.velocity))
        grid = k.s                                  # symmetric: 1 - grid[i] = grid[-1 - i]
        half = grid.size // 2                       # intervals starting below s = 1/2
        prefix = np.minimum.accumulate(rising)
        suffix = np.minimum.accumulate(falling[::-1])[::-1]
        i = np.arange(half)
        # blend end in [grid[i], grid[i+1]): rising points 0..i+1, falling points n-2-i..n-1
        self.interval_bound = np.minimum(prefix[i + 1], suffix[grid.size - 2 - i])
        self.lower, self.upper = grid[i], grid[i + 1]
        self.triangle_bound = min(prefix[half], suffix[grid.size - 1 - half])

    def largest_accelerations(self, rates: np.ndarray) -> np.ndarray:
        """Largest a (1/s^2) for each cruise rate of ``rates`` (R,) (1/s), all at once; a
        triangle where it exceeds rate^2."""
        v2 = (np.asarray(rates, dtype=float) ** 2)[:, None]
        with np.errstate(divide="ignore"):
            a_high = v2 / (2.0 * self.lower)        # blend end at the interval's start
            a_low = v2 / (2.0 * self.upper)
        candidate = np.minimum(a_high, self.interval_bound)
        best = np.max(np.where(candidate >= a_low, candidate, 0.0), axis=1)
        return np.maximum(best, np.minimum(v2[:, 0], self.triangle_bound))

    def largest_acceleration(self, rate: float) -> float:
        """Largest a (1/s^2) for cruise rate ``rate`` (1/s); a triangle if it exceeds rate^2."""
        return float(self.largest_accelerations(np.array([rate]))[0])

    def durations(self, rates: np.ndarray) -> np.ndarray:
        """Trapezoid durations (s) for cruise rates (R,): inf where no acceleration is allowed."""
        rates = np.asarray(rates, dtype=float)
        a = self.largest_accelerations(rates)
        with np.errstate(divide="ignore", invalid="ignore"):
            trapezoid = 1.0 / rates + rates / a
            triangle = 2.0 / np.sqrt(a)
        return np.where(a <= 0, np.inf, np.where(rates * rates >= a, triangle, trapezoid))

    def duration(self, rate: float) -> float:
        acceleration = self.largest_acceleration(rate)
        return math.inf if acceleration <= 0 else TrapezoidLaw.from_rates(rate, acceleration)[1]


SEARCH_RATES = 17
"""Cruise rates tried per round of the rate search: each round narrows the bracket 8 times."""
SEARCH_TOLERANCE = 1e-6
"""The rate search stops when its bracket is this fraction of the top rate."""


def fastest_trapezoid(problem: PlanProblem, path) -> tuple[TrapezoidLaw, float, dict]:
    """(law, shortest duration s, the trapezoid's rates) for one segment."""
    trapezoids = _Trapezoids(problem, path)
    top = trapezoids.top_rate
    if not math.isfinite(top) or top <= 0:
        raise Infeasible("the path does not move any cylinder", field="path")
    # The duration as a function of the cruise rate, on a grid of rates evaluated at once, then
    # on a grid between the best one's neighbours, until the bracket is SEARCH_TOLERANCE wide.
    low, high = 1e-3 * top, top
    rate = high
    while True:
        rates = np.linspace(low, high, SEARCH_RATES)
        i = int(np.argmin(trapezoids.durations(rates)))
        rate = float(rates[i])
        if high - low <= SEARCH_TOLERANCE * top:
            break
        low, high = rates[max(i - 1, 0)], rates[min(i + 1, SEARCH_RATES - 1)]
    acceleration = trapezoids.largest_acceleration(rate)
    law, shortest = TrapezoidLaw.from_rates(rate, acceleration)
    return law, shortest, {"cruise_rate": min(rate, math.sqrt(acceleration)),
                           "blend_acceleration": acceleration, "blend_fraction": law.blend}


def plan(problem: PlanProblem) -> PlanResult:
    """LSPB plan along ``problem.path`` (joint waypoints or a Cartesian path)."""
    if isinstance(problem.path, JointPath):
        validate_joint_waypoints(problem)
        waypoints = problem.path.waypoints
        paths = [(StraightJointPath(waypoints[i], waypoints[i + 1]), None)
                 for i in range(len(waypoints) - 1)]
    else:
        paths = []
        for tip_path in problem.path.segments:
            path = checked_tip_following_path(problem.machine, tip_path)
            paths.append((path, tip_path))
    segments, rates = [], []
    for path, tip_path in paths:
        law, shortest, trapezoid = fastest_trapezoid(problem, path)
        segments.append(Segment(path, law, shortest, unit_peaks(problem, path, law), tip_path))
        rates.append(trapezoid)
    return plan_segments(problem, NAME, segments, {"trapezoids": rates})
