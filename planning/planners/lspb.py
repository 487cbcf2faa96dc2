"""Linear segments with parabolic blends (LSPB): the shortest trapezoid in the path parameter.

On a Cartesian path the trapezoid is in s along the exact path; on joint waypoints each segment is
the straight joint-space line between two waypoints with a trapezoid in s, which is each joint's
trapezoid synchronised to start and finish together; the motion stops at every waypoint.

Every planned limit is a row ``a u + b x <= bound`` in (u, x) = (s'', s'^2) at points of the path
(``planning.constraints``: rod speed by direction, rod acceleration, pump flow, and with a load
cylinder force, outlet pressure and valve capacity). A trapezoid that accelerates at a1 to s = x,
cruises at v to s = y and brakes at a2 to rest (v^2 = 2 a1 x = 2 a2 (1 - y)) has three phases,
and each row counts only where it can bind:

- accelerating, s in [0, x]: (u, x) = (a1, 2 a1 s): a range of a1 at each s;
- cruising, s in [x, y]: (0, v^2): a range of v^2 at each s;
- braking, s in [y, 1]: (-a2, 2 a2 (1 - s)): a range of a2 at each s.

Its duration is (2 + x - y) / v, so for each pair (x, y) the largest v^2 every phase allows is
the best (``_RestSearch``): the pairs of a coarse grid of the path's, then every pair near the
best, then grids refined around both ends, twice. The trapezoid's shape is then fixed (its phases'
fractions of the duration, whatever v), and its duration is set from its peaks in time at 1 s
(``unit_peaks``; rates scale as 1/T, accelerations as 1/T^2), so no kinematic limit is crossed
between grid points; the dynamic ones are held exactly by ``plan_segments``.

The motion starts at rest with a step to a1 and ends at rest from a step at -a2, or starts from a
moving state along the path (``moving_trapezoid``); end velocities or accelerations are refused,
not ignored.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from planning.errors import Infeasible, InvalidProblem
from planning.interpolation.time_laws import TrapezoidLaw
from planning.paths.joint_paths import checked_tip_following_path, straight_joint_path
from planning.constraints import PathPoints, path_forces, planned_limits, rows_at
from planning.planners.diagnostics import PlanDiagnostics, TrapezoidRates
from planning.planners.load_limits import check_feasible_at_some_speed, own_speed_rounds
from planning.planners.path_following import (MARGIN, Segment, full_coefficients, law_stretch,
                                              plan_segments, unit_peaks)
from planning.planners.problem import JointPath, PlanProblem, PlanResult
from planning.planners.quintic import validate_joint_waypoints
from planning.planners.boundary import (START_HOLD, forwards_from_rest, path_rates,
                                       refuse_non_zero)
from planning.planners.brake_starts import latest_brake_starts
from planning.planners.sampling import limit_ratio, shortest_by_scaling

NAME = "lspb"
COARSE_STRIDES = (16, 4, 1)
"""The first round pairs every 16th point of the path's grid (of its 1,001) as blend end and brake
start, the next every 4th within 16 points of the best pairs', then every point within 4 of the
best."""
COARSE_CANDIDATES = 4
"""The first round's best pairs searched further (its grid can rank two close minima wrongly)."""
END_REFINE_POINTS = 16
"""Points added between the best blend end's neighbours and the best brake start's per round."""
END_REFINE_ROUNDS = 2
"""Rounds of refinement: both ends found to 2/1000 / 17^2 of s, about 7e-6."""


def _rows(problem, path, s, c1, c2, factor: float = 1.0, own=None):
    """(a, b, bound) (M, R) of every planned limit's rows (``planning.constraints``: the
    dynamic ones too with a load) at points s (M,) of ``path`` with rod coefficients c1, c2,
    positive bounds times ``factor``; ``own``: a trapezoid's path rate s' (1/s) as a function
    of s, at whose rod speeds the rows' tangents are taken, the friction credited where it
    eases a row (``PathPoints.own_speed``, ``friction_credit``: a model for the search, the
    exact limits decide the duration)."""
    constraints = planned_limits(problem)
    forces = None
    if len(constraints) > 3:
        forces = path_forces(problem.machine, path, problem.load, s)
    speed = None if own is None else np.abs(c1) * own(s)[:, None]
    rows = rows_at(constraints, PathPoints(c1, c2, forces, own_speed=speed,
                                           friction_credit=own is not None))
    return rows.a, rows.b, rows.bound * np.where(rows.bound > 0, factor, 1.0)


def _ranges(k: np.ndarray, bound: np.ndarray) -> np.ndarray:
    """(2 P, M): for P phases, the range [low, high] of z with ``k z <= bound`` on every row,
    ``k`` (P, M, R), ``bound`` (M, R); each phase's low before its high (high < low: none;
    low >= 0: the variables are rates and accelerations of a forward motion)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        if np.all(bound > 0):        # the kinematic rows: only upper bounds (k > 0) bind
            high = np.fmin.reduce(bound / np.where(k > 0, k, 0.0), axis=2)   # k <= 0: inf
            low = np.zeros_like(high)
        else:
            ratio = bound / k
            high = np.min(np.where(k > 0, ratio, np.inf), axis=2)
            low = np.max(np.where(k < 0, ratio, 0.0), axis=2)
            # gravity or soil alone break a row: no motion keeps it
            high = np.where(np.any((k == 0) & (bound < 0), axis=2), -np.inf, high)
    return np.stack([low, high], axis=1).reshape(2 * k.shape[0], -1)


def _phase_ranges(a, b, bound, s) -> np.ndarray:
    """(6, M): the ranges [low, high] (``_ranges``) at points s (M,) with rows ``a u + b x <=
    bound`` (M, R) of the acceleration a1 of a phase from rest through s (u = a1, x = 2 a1 s),
    of v^2 cruising through s (u = 0, x = v^2) and of the deceleration a2 of a brake to rest at
    s = 1 through s (u = -a2, x = 2 a2 (1 - s)), in that order."""
    column = s[:, None]
    return _ranges(np.stack([a + 2.0 * b * column, b, 2.0 * b * (1.0 - column) - a]), bound)


def _range_extremes(values: np.ndarray, points: np.ndarray, reduce, rows: np.ndarray,
                    columns: np.ndarray) -> np.ndarray:
    """(R, C): ``reduce`` (np.minimum or np.maximum) of ``values`` (N,) over the index range
    [points[rows[r]], points[columns[c]]] (``points`` sorted indices; ``rows``, ``columns``
    positions in it; meaningless where the row's is after the column's), from the extremes of
    the gaps between the points."""
    gaps = reduce.reduceat(values, points)            # [points[k], points[k + 1]), the last: to N
    identity = np.inf if reduce is np.minimum else -np.inf
    later = np.arange(points.size)[None, :] >= rows[:, None]
    running = reduce.accumulate(np.where(later, gaps[None, :], identity), axis=1)
    before = columns - 1                              # the gaps up to the column's point
    inside = np.where(before[None, :] >= rows[:, None], running[:, np.maximum(before, 0)],
                      identity)
    return reduce(inside, values[points[columns]][None, :])


def _brake_reach(s: np.ndarray, brake_low: np.ndarray,
                 brake_high: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The range of the cruise's v^2 from which a brake starting at each point s (N,) reaches
    rest at s = 1 within the brake's rows: v^2 = 2 a (1 - s), a within the brake's range at
    every point from s on (suffix extremes of ``brake_low``, ``brake_high``, 1/s^2)."""
    room = 2.0 * (1.0 - s)
    return (room * np.maximum.accumulate(brake_low[::-1])[::-1],
            room * np.minimum.accumulate(brake_high[::-1])[::-1])


class _RestSearch:
    """The shortest trapezoid from rest to rest on a grid of s: accelerate at a1 to s = x, cruise
    at v to s = y, brake at a2 to rest, x and y points of the grid, x <= y. Its duration is
    (2 + x - y) / v with v^2 = 2 a1 x = 2 a2 (1 - y), so for each pair (x, y) the largest v^2
    that every row allows over each phase is the best: the least of the accelerating rows' over
    [0, x] (prefix extremes), the cruise's over [x, y] (``_range_extremes``) and the brake's over
    [y, 1] (suffix extremes). ``ranges``: ``_phase_ranges`` at the points ``s``, (6, N)."""

    def __init__(self, s: np.ndarray, ranges: np.ndarray) -> None:
        self.s, self.ranges = s, ranges
        acc_low, acc_high, self.cruise_low, self.cruise_high, brake_low, brake_high = ranges
        self.acc = (2.0 * s * np.maximum.accumulate(acc_low),
                    2.0 * s * np.minimum.accumulate(acc_high))
        self.brake = _brake_reach(s, brake_low, brake_high)
        # lower bounds come only from rows gravity or soil push against (a load)
        self.bounded_below = bool(np.any(ranges[0::2] > 0))

    @classmethod
    def of_rows(cls, s, a, b, bound) -> "_RestSearch":
        return cls(s, _phase_ranges(a, b, bound, s))

    def with_points(self, s: np.ndarray, a, b, bound) -> "_RestSearch":
        """The same search with the points s (not already in it) and their rows added."""
        order = np.argsort(np.concatenate([self.s, s]), kind="stable")
        added = _phase_ranges(a, b, bound, s)
        return _RestSearch(np.concatenate([self.s, s])[order],
                           np.concatenate([self.ranges, added], axis=1)[:, order])

    def best(self, ends: np.ndarray, starts: np.ndarray,
             count: int = 1) -> list[tuple[int, int, float]]:
        """[(i, m, duration (s)), ...]: the ``count`` shortest trapezoids, the shortest first,
        whose blend ends at s[i], i of ``ends``, and whose brake starts at s[m], m of
        ``starts`` (sorted indices; duration inf: none keeps the rows)."""
        points = np.union1d(ends, starts)
        rows, columns = np.searchsorted(points, ends), np.searchsorted(points, starts)
        i, m = ends[:, None], starts[None, :]
        high = np.minimum(np.minimum(self.acc[1][i], self.brake[1][m]),
                          _range_extremes(self.cruise_high, points, np.minimum, rows, columns))
        good = (high > 0) & (i > 0) & (m < self.s.size - 1) & (i <= m)
        if self.bounded_below:
            low = np.maximum(np.maximum(self.acc[0][i], self.brake[0][m]),
                             _range_extremes(self.cruise_low, points, np.maximum, rows,
                                             columns))
            good &= high >= low
        with np.errstate(divide="ignore", invalid="ignore"):
            durations = np.where(good, (2.0 + self.s[i] - self.s[m]) / np.sqrt(high),
                                 np.inf).ravel()
        if count > 1 and durations.size > count:
            order = np.argpartition(durations, count)[:count]
            order = order[np.argsort(durations[order])]
        else:
            order = [int(np.argmin(durations))]
        return [(int(ends[k // starts.size]), int(starts[k % starts.size]),
                 float(durations[k])) for k in order]


def _window(index: int, size: int, width: int, stride: int = 1) -> np.ndarray:
    """Indices within ``width`` of ``index`` (every ``stride``-th) of a grid of ``size``."""
    return np.unique(np.clip(np.arange(index - width, index + width + 1, stride), 0, size - 1))


OWN_ROUNDS = 4
"""Searches at most with the dynamic rows' tangents at the last answer's own rod speeds."""


def best_trapezoid(problem: PlanProblem, path, tip_path=None) -> tuple[float, float]:
    """(x, y): the blend end and brake start in s of the shortest trapezoid from rest to rest
    along ``path`` (x = y: a triangle), every planned limit counted where it can bind: the
    accelerating rows over [0, x], the cruise's over [x, y], the braking rows over [y, 1].
    With dynamic limits, searched again with their rows' tangents at the own rod speeds of
    the last answer (``load_limits.own_speed_rounds``: each search's rows are safe, and exact
    for the answer they were taken at)."""
    full = full_coefficients(problem.machine, path)
    x, y, duration = _search(problem, path, full, tip_path)
    if len(planned_limits(problem)) <= 3:
        return x, y
    found = {duration: (x, y)}

    def again(reference: float):
        x, y = found[reference]
        v = (2.0 + x - y) / reference               # the cruise rate, 1/s

        def rate(s):
            return np.sqrt(np.maximum(np.minimum.reduce([
                v * v * s / x if x > 0 else np.full_like(s, np.inf), np.full_like(s, v * v),
                v * v * (1.0 - s) / (1.0 - y) if y < 1 else np.full_like(s, np.inf)]), 0.0))

        x, y, duration = _search(problem, path, full, tip_path, rate)
        found[duration] = (x, y)
        return duration, (x, y)

    _, better = own_speed_rounds(again, duration, 0.0, OWN_ROUNDS)
    return better if better is not None else (x, y)


def _search(problem: PlanProblem, path, full, tip_path=None, own=None):
    """(x, y, duration (s) under the rows) of ``best_trapezoid``'s search, its rows' tangents
    at the rod speeds of the path rate ``own`` (s -> s', 1/s) if given."""
    s, velocity = full.s, full.velocity
    search = _RestSearch.of_rows(s, *_rows(problem, path, s, velocity, full.curvature,
                                           own=own))
    coarse = np.unique(np.concatenate([np.arange(0, s.size, COARSE_STRIDES[0]), [s.size - 1]]))
    found = search.best(coarse, coarse, COARSE_CANDIDATES)
    if not math.isfinite(found[0][2]):
        if np.all(velocity == 0):
            raise Infeasible("the path does not move any cylinder", field="path")
        # gravity, payload or soil alone break a dynamic limit somewhere: that, named
        check_feasible_at_some_speed(problem, path, full, s, tip_path)
        raise Infeasible("no trapezoid keeps the limits along the path", field="path")
    for wide, stride in zip(COARSE_STRIDES, COARSE_STRIDES[1:]):
        ends, starts = (np.unique(np.concatenate([_window(pair[k], s.size, wide, stride)
                                                  for pair in found])) for k in (0, 1))
        found = search.best(ends, starts)
    i, m, _ = found[0]
    for _ in range(END_REFINE_ROUNDS):
        s = search.s
        added = np.concatenate([
            np.linspace(s[max(k - 1, 0)], s[min(k + 1, s.size - 1)], END_REFINE_POINTS + 2)[1:-1]
            for k in (i, m)])
        added = np.setdiff1d(added, s)
        x, y = s[i], s[m]
        search = search.with_points(added, *_rows(problem, path, added, *full.at(added),
                                                  own=own))
        s = search.s
        i, m = int(np.searchsorted(s, x)), int(np.searchsorted(s, y))
        width = END_REFINE_POINTS // 2 + 2          # the bracket refined, and its ends
        i, m, duration = search.best(_window(i, s.size, width), _window(m, s.size, width))[0]
    return float(search.s[i]), float(search.s[m]), duration


def _fastest(problem: PlanProblem, path, tip_path=None) -> tuple[Segment, TrapezoidRates]:
    """The shortest trapezoid along ``path`` as a segment, and its rates: the shape of
    ``best_trapezoid``, its duration set from its exact peaks in time (``unit_peaks``; rates
    scale as 1/T, accelerations as 1/T^2), so no limit is crossed between grid points (the
    dynamic ones are held by ``plan_segments``)."""
    x, y = best_trapezoid(problem, path, tip_path)
    whole = 2.0 + x - y                      # the duration at v = 1
    law = TrapezoidLaw(2.0 * x / whole, 2.0 * (1.0 - y) / whole)
    peaks = unit_peaks(problem, path, law)
    shortest = shortest_by_scaling(peaks, problem.limits, MARGIN)
    cruise = law.rate / shortest                         # ds/dt, 1/s
    rates = TrapezoidRates(cruise_rate=cruise, blend_acceleration=cruise / (law.blend * shortest),
                           blend_end=x, blend_fraction=law.blend, brake_start=y,
                           brake_acceleration=cruise / (law.fall * shortest))
    return Segment(path, law, shortest, peaks, tip_path), rates


ROUND_OFF_ACCELERATION = 1e-9
"""A start path acceleration below this times s'^2 is a cruise (a previous plan's samples carry
round-off of ~1e-16)."""
MOVING_TIGHTENING = (1e-6, 1e-4, 1e-3, 1e-2, 3e-2, 1e-1)
"""Relative tightenings of the limits in the moving-start search, tried in turn until the exact
peaks of its trapezoid are within the limits (a grid search can cross them between points)."""


def _refuse_boundary_rates(problem: PlanProblem, moving_start: bool) -> None:
    """LSPB ends at rest: an end velocity or acceleration other than zero cannot be honoured. (A
    moving start, or a start acceleration at rest, is planned by ``moving_trapezoid``.)"""
    b = problem.boundary
    names = ["end_velocity", "end_acceleration"]
    if not moving_start:
        names.insert(0, "start_acceleration")
    refuse_non_zero(b, names, "LSPB plans end at rest and start either at rest (with a step in "
                              "acceleration) or from a moving start_velocity along the path; "
                              "for this boundary state use quintic or min_jerk")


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
        try:
            x, y, v = _moving_search(problem, path, full, rate, acceleration, 1.0 - tightening)
        except Infeasible as refused:
            if tightening != MOVING_TIGHTENING[0]:
                raise
            try:    # a start on a limit (a replan of a plan's own brake) has no room for the
                    # tightening: the untightened rows, held exactly by the check below
                x, y, v = _moving_search(problem, path, full, rate, acceleration, 1.0)
            except Infeasible:
                raise _too_fast(refused, problem, path, full, rate, acceleration) from None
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
        dynamic = law_stretch(problem, path, law, tip_path, law.duration)
        if ratio <= 1.0 + MARGIN and dynamic * (1.0 + MARGIN) <= law.duration:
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


def _too_fast(refused: Infeasible, problem, path, full, rate: float,
              acceleration: float) -> Infeasible:
    """``refused`` (a start the search cannot plan) with its value and limit: the start path
    rate (1/s) and the fastest one from which a trapezoid with the same first-phase
    ``acceleration`` keeps the limits, found by a scan of 16 rates below ``rate`` and bisection
    above the fastest that plans; naming ``start_acceleration`` when no rate plans with it."""
    def plans(r: float) -> bool:
        try:
            _moving_search(problem, path, full, r, acceleration, 1.0)
        except Infeasible:
            return False
        return True

    held = (f"the start's path acceleration s'' = {acceleration:.6g} 1/s^2 (held by the first "
            "phase)")
    low = next((r for r in rate * np.arange(15, 0, -1) / 16 if plans(r)), None)
    if low is None:     # no rate plans with it: the acceleration is what no trapezoid can hold
        return Infeasible(f"{refused.message}: no start rate up to {rate:.6g} 1/s plans with "
                          f"{held}; toppra, quintic or jerk_limited may plan this state",
                          field="start_acceleration", value=acceleration, limit=None)
    high = low + rate / 16
    for _ in range(24):
        middle = 0.5 * (low + high)
        low, high = (middle, high) if plans(middle) else (low, middle)
    return Infeasible(f"{refused.message}: the path rate {rate:.6g} 1/s at the start against at "
                      f"most {low:.6g} 1/s with {held}", field=refused.field, value=rate,
                      limit=low)


def _moving_bounds(problem, path, s, c1, c2, v0: float, a1: float, factor: float):
    """At points s (M,) of ``path`` with rod coefficients c1, c2: whether the first phase
    (u = a1, x = v0^2 + 2 a1 s) keeps every planned limit's rows (``_rows``, bounds times
    ``factor``), and the range [low, high] of v^2 a cruise (u = 0, x = v^2) and of a a brake
    (u = -a, x = 2 a (1 - s)) may have there (M,) each."""
    a, b, bound = _rows(problem, path, s, c1, c2, factor)
    x = v0 * v0 + 2.0 * a1 * s
    moves = (x > 0) | ((x == 0) & (a1 > 0))    # at rest only where it starts accelerating
    first = moves & np.all(a * a1 + b * x[:, None] <= bound, axis=1)
    ranges = _ranges(np.stack([b, 2.0 * b * (1.0 - s[:, None]) - a]), bound)
    return first, (ranges[0], ranges[1]), (ranges[2], ranges[3])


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
    reach_low, reach_high = _brake_reach(s, brake_low, brake_high)
    n = s.size
    latest = latest_brake_starts(*(np.ascontiguousarray(a, dtype=dtype) for a, dtype in (
        (ends, np.int64), (v2, float), (reach_low, float), (reach_high, float),
        (cruise_low, float), (cruise_high, float))))
    has = latest >= 0
    if not has.any():
        raise Infeasible("no trapezoid from this start_velocity keeps the limits along the "
                         "path: it cannot brake to rest by the path's end",
                         field="start_velocity")
    latest = np.where(has, latest, n - 1)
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
            rate, acceleration, _ = path_rates(path, 0.0, b.start_velocity,
                                               b.stated_acceleration("start"))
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
