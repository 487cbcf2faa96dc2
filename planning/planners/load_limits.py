"""The dynamic limits (cylinder force, valve capacity) for the planners along a path: the
shortest stretch of a law's shape, the force peaks of a planned segment, and the answer when no
speed makes a path feasible."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from planning.constraints import (ForcePeaks, PathPoints, dynamic_needs, load_limits,
                                  motion_points, path_forces, refined_maxima, rod_motion,
                                  rows_at, shortest_stretch, stretch_needs, worst)
from planning.constraints.base import RodMotion
from planning.dynamics.rod_forces import RodForceModel
from planning.errors import Infeasible
from planning.kinematics.tip import tip_pose
from planning.machine.model import JOINTS

DEPTH_STEPS = 16
"""Bisection steps for the deepest feasible cut (a 0.5 m cut to 8 micrometres)."""
DEPTH_POINTS = 1001
"""Points in s at which each trial cut is checked (as many as a path's force terms)."""


def _points(problem, path, coefficients, s) -> PathPoints:
    c1, c2 = coefficients.at(s)
    return PathPoints(c1, c2, path_forces(problem.machine, path, problem.load, s))


def dense_points(problem, path, law, coefficients, dense_times, reference=None,
                 credit: bool = False):
    """(s, s', s'' of ``law`` at 1 s (M,) each, the path's points there) at ``dense_times``:
    what the dense dynamic check and the segment's force peaks both take. ``reference`` (s):
    the points carry the own rod speeds of the law stretched to it (``PathPoints.own_speed``;
    ``credit``: its ``friction_credit``)."""
    s, s1, s2, _ = law.unit(dense_times)
    points = _points(problem, path, coefficients, s)
    if reference is not None:
        points = dataclasses.replace(points, own_speed=np.abs(points.c1 * s1[:, None])
                                     / reference, friction_credit=credit)
    return s, s1, s2, points


@dataclasses.dataclass(frozen=True)
class DenseLoadCheck:
    """The dynamic limits of a law's shape on its dense grid: ``points`` (``dense_points``
    there), the shortest duration (s) each point allows it (``shortest``, (M,)), and whether
    gravity and soil alone leave every row satisfiable there (``feasible``)."""

    points: tuple
    shortest: np.ndarray
    feasible: bool
    times: np.ndarray | None = None     # the law's normalised times of ``points``
    reference: float | None = None      # the duration (s) whose own speeds its tangents take
    credit: bool = False                # and friction credited there (``dense_points``)

    def over(self, grid: np.ndarray, duration: float) -> np.ndarray:
        """(N-1,) bool: the intervals of ``grid`` (in s) with a point that asks for more than
        ``duration`` (s)."""
        s = self.points[0][self.shortest > duration]
        out = np.zeros(grid.size - 1, dtype=bool)
        out[np.clip(np.searchsorted(grid, s, side="right") - 1, 0, grid.size - 2)] = True
        return out

    def near(self, grid: np.ndarray, duration: float, band: float) -> np.ndarray:
        """(N-1,) 1.0 for the intervals of ``grid`` with a point that asks for more than
        (1 - ``band``) ``duration`` (s), 0.0 for the others."""
        return self.over(grid, duration * (1.0 - band)).astype(float)

    def exact(self, problem, path, law, coefficients, floor: float) -> float:
        """The law's shortest duration (s) under the dynamic limits exactly, as ``law_stretch``
        finds it, from this check's values at its times: every local maximum that could reach
        ``floor`` (s) refined between them (inf where gravity and soil alone break a limit
        between them: the plan's check names it)."""
        limits = load_limits(problem)

        def need(t):
            _, s1, s2, points = dense_points(problem, path, law, coefficients, t,
                                             self.reference, self.credit)
            return dynamic_needs(limits, points, s2, s1 * s1)[0][:, None]

        best, _ = refined_maxima(need, self.times, self.shortest[:, None] ** 2,
                                 STRETCH_CANDIDATES, np.array([floor**2]), STRETCH_BAND)
        return float(np.sqrt(best[0])) if np.isfinite(best[0]) else np.inf


def dense_load_check(problem, path, law, coefficients, dense_times,
                     reference: float | None = None,
                     credit: bool = False) -> DenseLoadCheck | None:
    """``DenseLoadCheck`` of ``law`` along ``path`` at ``dense_times`` (None without dynamic
    limits): what ``law_stretch`` finds on a grid, point by point, for a planner that refines where a
    limit is crossed between its own points; ``reference`` (s), ``credit`` as
    ``dense_points``."""
    limits = load_limits(problem)
    if not limits:
        return None
    points = dense_points(problem, path, law, coefficients, dense_times, reference, credit)
    s, s1, s2, at = points
    need, feasible = dynamic_needs(limits, at, s2, s1 * s1)
    return DenseLoadCheck(points, np.sqrt(need), feasible,
                          np.asarray(dense_times, dtype=float), reference, credit)


@dataclasses.dataclass(frozen=True)
class GridRows:
    """The dynamic limits' rows at the points ``s`` (M,) of a path's kept grid (``rows``): a
    row depends on the point of the path alone, not on the time law that passes it, so a search
    over laws takes them once and each law only at its rates there (``stretch``)."""

    s: np.ndarray
    rows: object

    def stretch(self, u, x) -> float:
        """The least stretch (s) of a law whose (u, x) = (s'', s'^2) at 1 s are ``u``, ``x``
        (M,) at the grid's points: what ``law_stretch`` finds on its grid, here on the path's."""
        return float(np.sqrt(stretch_needs(self.rows, u, x).max(initial=0.0)))


def grid_rows(problem, path, coefficients) -> GridRows | None:
    """``GridRows`` of ``path`` on its coefficients' grid (``coefficients.s``, the kept rod
    coefficients and force terms there, not interpolated); None without dynamic limits, or
    where gravity and soil alone break one on the grid (``law_stretch`` then says where)."""
    limits = load_limits(problem)
    if not limits:
        return None
    s = coefficients.s
    rows = rows_at(limits, PathPoints(coefficients.velocity, coefficients.curvature,
                                      path_forces(problem.machine, path, problem.load, s)))
    if np.any(rows.bound < 0):
        return None
    return GridRows(s, rows)


STRETCH_CANDIDATES = 8
"""Local maxima of a motion's stretch refined at most (``motion_stretch``): the highest."""
STRETCH_BAND = 0.1
"""Local maxima within this fraction of the largest (or of the caller's floor) are refined: a
row's need can be sharp (an outlet chamber's, where the load nears the one at which it reaches
its relief at rest; 4.8 % between two of 1,000 points a segment was seen), and a refinement
costs about one evaluation of the rows a round, whatever its number of brackets."""


def motion_stretch(problem, motion, times, tip_path=None, floor: float | None = 0.0) -> float:
    """The least time stretch (-) that would bring a continuous motion (``motion.at(t)`` -> q,
    q', q'', ...: a ``PlanMotion``) within the dynamic limits when stretched rest to rest: <= 1
    means it keeps them as it is; 0 without dynamic limits. Exact, not on a grid: the square
    of the stretch each time asks for (the rows of ``motion_points`` at (u, x) = (0, 1)) at
    ``times`` (s), and every local maximum of it near the largest refined between them
    (``refined_maxima``), so a peak between two times is not missed; only those that could
    reach ``floor`` (a stretch, -: what the caller compares it with), and none with ``floor``
    None (the largest at ``times``, for a search that checks its answer). ``Infeasible`` when
    gravity and soil alone break a limit somewhere (with the deepest feasible cut when
    ``tip_path``, the tip path the motion follows, is a dig)."""
    limits = load_limits(problem)
    if not limits:
        return 0.0

    def at(t, reference=None):
        q, qd, qdd = motion.at(t)[:3]
        points = motion_points(problem.machine, problem.load, q, qd, qdd)
        if reference is not None:
            points = dataclasses.replace(points, own_speed=np.abs(points.c1) / reference)
        return rows_at(limits, points), np.zeros(t.size), np.ones(t.size), lambda k: q[k:k + 1]

    return _own_speed_rounds(lambda reference, known=None: _refined_stretch(
        problem, lambda t: at(t, reference), times, tip_path, floor), floor)


def law_stretch(problem, path, law, coefficients, times, tip_path=None,
                floor: float | None = 0.0, known: tuple | None = None) -> float:
    """The shortest duration (s) of ``law``'s shape along ``path`` under the dynamic limits (0
    without them), as ``motion_stretch`` finds it for a motion: the rows at the law's points
    (``dense_points``: the path's kept rod coefficients and force terms, interpolated) with its
    (u, x) = (s'', s'^2) at 1 s, at ``times`` (normalised) and refined between them where a
    local maximum could reach ``floor`` (s). ``known``: (rows, u, x) at ``times``, if the
    caller has them (the times where the law passes a ``GridRows``' points)."""
    limits = load_limits(problem)
    if not limits:
        return 0.0

    def at(t, reference=None):
        s, s1, s2, points = dense_points(problem, path, law, coefficients, t, reference)
        return (rows_at(limits, points), s2, s1 * s1,
                lambda k: path.derivatives(s[k:k + 1], order=2)[0])

    return _own_speed_rounds(lambda reference, known=known: _refined_stretch(
        problem, lambda t: at(t, reference), times, tip_path, floor, known), floor)


OWN_ROUNDS = 6
"""Re-solves at most with the rows' tangents at the plan's own rod speeds (``own_speed_rounds``)."""
OWN_TOLERANCE = 1e-5
"""Relative change of the duration at which those re-solves stop."""


def own_speed_rounds(solve, first: float, floor: float | None, rounds: int = OWN_ROUNDS,
                     tolerance: float = OWN_TOLERANCE):
    """The rows' tangents (the seal friction's viscous bound, the outlet chamber's w(L)^2) taken
    again where the plan is: ``solve(reference)`` -> (duration (s), what) solves under the rows
    with their tangents at the own rod speeds of the plan of duration ``reference`` (s) (the
    rows exact for that plan, ``PathPoints.own_speed``); from ``first`` (the duration under the
    rows at their default tangents), while that shortens the plan by more than ``tolerance``
    relative, at most ``rounds`` times. Every tangent is safe, so every answer holds the exact
    limits; the plan of duration ``reference`` holds the rows taken at its own speeds, so each
    answer is at most its reference (to round-off) and the rounds settle where the rows are
    exact: at the shortest duration under the exact limits where they bind. (the shortest
    duration (s), its ``what``: the first ``solve``'s None if none was shorter). None
    ``floor``, or ``first`` at or below it (s, the duration the caller compares it with: the
    planned load does not set the plan), makes none."""
    best, what = first, None
    if floor is None or not first > floor or not np.isfinite(first):
        return best, what
    reference = first
    for _ in range(rounds):
        found, found_what = solve(reference)
        if found < best:
            best, what = found, found_what
        if not found < reference * (1.0 - tolerance):
            break
        reference = found
    return best, what


def _own_speed_rounds(stretch, floor: float | None) -> float:
    """``own_speed_rounds`` of a law or motion stretch: ``stretch(reference)`` -> the least
    stretch with the tangents at the own speeds of the law stretched to ``reference`` (None:
    at their defaults)."""
    first = stretch(None)
    return own_speed_rounds(lambda reference: (stretch(reference, None), None), first,
                            floor)[0]


def _refined_stretch(problem, at, times, tip_path, floor: float | None,
                     known: tuple | None = None) -> float:
    """The least stretch of a law or motion whose rows and (u, x) at times t are ``at(t)`` ->
    (rows, u, x, pose: point -> its joint angles (1, 3)): the largest at ``times`` (``known``:
    their (rows, u, x) there, if the caller has them), every local maximum there that could
    reach ``floor`` refined (``refined_maxima``; ``floor`` None: none); ``Infeasible`` where
    gravity and soil alone break a limit."""
    def need(t):
        rows, u, x, _ = at(t)
        return stretch_needs(rows, u, x).max(axis=1, keepdims=True)

    times = np.asarray(times, dtype=float)
    if known is None:
        rows, u, x, pose = at(times)
    else:
        (rows, u, x), pose = known, lambda k: at(times[k:k + 1])[3](0)
    stretch = shortest_stretch(rows, u, x)
    if stretch.impossible is not None:
        raise _infeasible_at_any_speed(problem, pose(stretch.impossible[0]), rows,
                                       stretch.impossible, tip_path)
    if floor is None:
        return stretch.factor
    values = stretch_needs(rows, u, x).max(axis=1, keepdims=True)
    best, where = refined_maxima(need, times, values, STRETCH_CANDIDATES, np.array([floor**2]),
                                 STRETCH_BAND)
    if not np.isfinite(best[0]):        # a limit gravity and soil alone break between times
        rows, _, _, pose = at(where)
        raise _infeasible_at_any_speed(problem, pose(0), rows,
                                       (0, int(np.argmin(rows.bound[0]))), tip_path)
    return float(np.sqrt(best[0]))


def motion_force_peaks(problem, motion, times) -> ForcePeaks | None:
    """Force and valve peaks of a continuous motion at ``times`` (s; None without a load): the
    summary's take the largest of these and the motion's refined around its samples'
    (``sampling.assemble_result``)."""
    if problem.load is None:
        return None
    q, qd, qdd = motion.at(np.asarray(times, dtype=float))[:3]
    return ForcePeaks.of(problem.machine, rod_motion(problem.machine, problem.load, q, qd, qdd))


def check_feasible_at_some_speed(problem, path, coefficients, s, tip_path=None) -> None:
    """``Infeasible`` (as ``law_stretch``) when gravity and soil alone break a dynamic limit at
    one of the (M,) points ``s`` of ``path``."""
    limits = load_limits(problem)
    if not limits:
        return
    rows = rows_at(limits, _points(problem, path, coefficients, s))
    if np.any(rows.bound < 0):
        point, row = np.unravel_index(int(np.argmin(rows.bound)), rows.bound.shape)
        q = path.derivatives(s[point:point + 1], order=2)[0]
        raise _infeasible_at_any_speed(problem, q, rows, (int(point), int(row)), tip_path)


FEASIBLE_POINTS = 201
"""Points in s at which a path is checked feasible at some speed before an optimiser plans it."""


def path_rows(problem, path, coefficients, tip_path=None):
    """For an optimiser's NLP (``planning.optimisation.frozen_rows``): s (M,) -> the dynamic
    limits' rows at those points of ``path``, or None without dynamic limits. ``Infeasible``
    first (as ``law_stretch``) when gravity and soil alone break a limit on the path."""
    limits = load_limits(problem)
    if not limits:
        return None
    check_feasible_at_some_speed(problem, path, coefficients,
                                 np.linspace(0.0, 1.0, FEASIBLE_POINTS), tip_path)
    return lambda s: rows_at(limits, dataclasses.replace(_points(problem, path, coefficients, s),
                                                         tangent_at_speed_limit=True))


def held_at_rest(problem, q) -> bool:
    """Whether gravity, payload and soil alone leave every dynamic limit satisfiable at the
    poses ``q`` (M, 3) (at rest: no speed can do better there)."""
    limits = load_limits(problem)
    if not limits:
        return True
    zero = np.zeros_like(q)
    return not np.any(rows_at(limits, motion_points(problem.machine, problem.load, q, zero,
                                                    zero)).bound < 0)


def motion_rows(problem):
    """For a joint-space optimiser's NLP: (q, qd, qdd) (M, 3) each -> the dynamic limits' rows
    of that motion at (u, x) = (0, 1) (``motion_points``), or None without dynamic limits."""
    limits = load_limits(problem)
    if not limits:
        return None
    return lambda q, qd, qdd: rows_at(limits, dataclasses.replace(
        motion_points(problem.machine, problem.load, q, qd, qdd), tangent_at_speed_limit=True))


def _infeasible_at_any_speed(problem, q, rows, where, tip_path=None) -> Infeasible:
    """The answer when no speed helps: at joint angles ``q`` (1, 3), the (point, row) ``where``
    of ``rows`` has a negative bound."""
    point, row = where
    label = rows.labels[row]
    cylinder = next(name for name in JOINTS if label.startswith(name))
    x, y = (float(v) for v in tip_pose(problem.machine, q)[0, :2])
    force_row = [i for i, name in enumerate(rows.labels) if name.startswith(cylinder)
                 and "force" in name and rows.bound[point, i] < 0]
    row = force_row[0] if force_row else row     # a force row, not the valve's, names it
    label = rows.labels[row]
    available = float(rows.limit[point, row])
    needed = available - float(rows.bound[point, row])
    outlet = "outlet" in label
    from planning.constraints import FORCE_MARGIN, PRESSURE_MARGIN
    margin = PRESSURE_MARGIN if outlet else FORCE_MARGIN
    way = "extending" if "extending" in label else "retracting"
    if outlet:
        way = "against its motion"
    against = (f"the {available:.0f} N it may hold before its outlet chamber reaches "
               f"{margin:g} x the port relief" if outlet
               else f"the {available:.0f} N it may use ({margin:g} x the relief force)")
    details = [{"field": "load", "message": f"{label} beyond the relief at rest",
                "value": {"cylinder": cylinder, "x": x, "y": y, "force_needed": needed,
                          "force_available": available, "force_margin": margin}}]
    depth = ""
    if _digs(tip_path):
        deepest = _deepest_feasible_depth(problem, tip_path)
        if deepest is None:
            depth = "; no cut is feasible with this soil and payload, not even a flat one"
            details.append({"field": "path.depth", "message": "no depth of cut is feasible "
                            "with this soil and payload (the same start, end and bucket "
                            "angles), not even 0 m", "value": None})
        else:
            depth = f"; the deepest feasible cut is {deepest:.3f} m"
            details.append({"field": "path.depth", "message": "the deepest cut feasible with "
                            "this soil and payload (the same start, end and bucket angles)",
                            "value": deepest})
    load = problem.load
    return Infeasible(
        f"no speed makes this path feasible: at (x, y) = ({x:.3f}, {y:.3f}) m the {cylinder} "
        f"cylinder needs {needed:.0f} N {way} "
        f"(gravity, {load.payload_kg:g} kg payload"
        f"{', soil ' + load.soil.name if load.soil else ''}, friction) against {against}"
        + depth,
        field="load", value=needed, limit=available, details=details)


def _digs(tip_path) -> bool:
    """Whether ``tip_path`` is a digging parabola (a cut below the line of its ends)."""
    from planning.paths.tip_paths import ParabolaPath

    return isinstance(tip_path, ParabolaPath) and tip_path.depth > 0


def _deepest_feasible_depth(problem, tip_path) -> float | None:
    """For a digging parabola (``_digs``): the largest depth (m) at which gravity, payload and
    soil leave every dynamic limit satisfiable at some speed, by bisection; None when not even
    the flat cut (depth 0) is."""
    from planning.paths.joint_paths import TipFollowingPath

    limits = load_limits(problem)
    s = np.linspace(0.0, 1.0, DEPTH_POINTS)

    def feasible(depth: float) -> bool:
        path = TipFollowingPath(problem.machine, dataclasses.replace(tip_path, depth=depth))
        q, qs, qss, _ = path.derivatives(s, order=2)
        points = motion_points(problem.machine, problem.load, q, qs, qss)
        return not np.any(rows_at(limits, points).bound < 0)

    low, high = 0.0, float(tip_path.depth)
    try:
        if not feasible(low):
            return None
        for _ in range(DEPTH_STEPS):
            middle = 0.5 * (low + high)
            low, high = (middle, high) if feasible(middle) else (low, middle)
    except Exception:      # a shallower parabola can leave the workspace: keep what was found
        pass
    return low


def _segment_motion(problem, path, law, duration: float, coefficients, dense_times,
                    points=None):
    """The rod motion of one planned segment on the law's dense grid (exact friction, the soil
    at its smoothed magnitude); ``points``: ``dense_points`` there, if the caller has them."""
    model = RodForceModel.of(problem.machine, problem.load)
    _, s1, s2, points = points or dense_points(problem, path, law, coefficients, dense_times)
    sd, sdd = s1 / duration, s2 / duration**2
    c1, c2 = points.c1, points.c2
    velocity = c1 * sd[:, None]
    force = model.along_path(points.forces, velocity, sd, sdd)
    return RodMotion(velocity, c2 * sd[:, None]**2 + c1 * sdd[:, None], force)


def segment_force_peaks(problem, path, law, duration: float, coefficients,
                        dense_times, points=None) -> ForcePeaks:
    """Peaks of the required force and valve ratios of one planned segment, on the law's dense
    grid (``points``: ``dense_points`` there, if the caller has them)."""
    return ForcePeaks.of(problem.machine, _segment_motion(problem, path, law, duration,
                                                          coefficients, dense_times, points))


def segment_reason(problem, path, law, duration: float, coefficients, dense_times) -> str:
    """A phrase naming the dynamic limit one segment breaks most at ``duration`` (s)."""
    return worst(load_limits(problem), _segment_motion(problem, path, law, duration,
                                                       coefficients, dense_times))[1]


def motion_reason(problem, motion, times) -> str:
    """A phrase naming the dynamic limit a continuous motion breaks most at ``times`` (s)."""
    q, qd, qdd = motion.at(np.asarray(times, dtype=float))[:3]
    return worst(load_limits(problem), rod_motion(problem.machine, problem.load, q, qd, qdd))[1]


EXACT_MARGIN = 1e-6
"""Largest value over limit (less 1) the exact search of a law's shortest duration aims below."""
EXACT_TOLERANCE = 1e-6
"""Relative width of the bracket at which that search stops (its answer its feasible end)."""
EXACT_RAISES = 8
"""Steps up from the rows' answer at most where the limits' check finds it over by round-off."""
EXACT_STEPS = 40
"""Evaluations of the exact limits that search makes at most."""
EXACT_CANDIDATES = 3
"""Local maxima of each ratio refined by ``law_ratio``, at most (the highest near its largest)."""


def law_ratio(problem, path, law, duration: float, times) -> float:
    """The largest value over limit of the dynamic limits on ``law`` stretched to ``duration``
    (s), each limit's own ``ratios`` of the rod motion, not its rows (the exact seal friction,
    the soil at its smoothed magnitude: as the plan's samples and summary report them; the
    force terms interpolated along the path as the rows take them, to about 1e-9 of the force,
    which ``EXACT_MARGIN`` covers) at ``times`` (normalised) and every local maximum near 1 or
    above refined between them (``refined_maxima``)."""
    from planning.planners.path_following import full_coefficients

    limits = load_limits(problem)
    coefficients = full_coefficients(problem.machine, path)

    def ratios(t):
        motion = _segment_motion(problem, path, law, duration, coefficients, t)
        return np.concatenate([limit.ratios(motion) for limit in limits], axis=1)

    times = np.asarray(times, dtype=float)
    values = ratios(times)
    best, _ = refined_maxima(ratios, times, values, EXACT_CANDIDATES,
                             np.ones(values.shape[1]), STRETCH_BAND)
    return float(best.max())


def exact_law_shortest(problem, path, law, times, low: float, high: float) -> float:
    """The shortest duration (s) of ``law``'s shape in [``low``, ``high``] under the dynamic
    limits exactly (``law_ratio`` at most 1 - ``EXACT_MARGIN``): ``high`` a duration that holds
    them (the rows' answer: every row is safe), ``low`` the shortest the other limits allow.
    Their rows bound what is not linear in the law's (s'', s'^2) from the safe side (the outlet
    chamber's w(L)^2 by a tangent, the seal friction by its largest magnitude where it eases a
    row): here the limits decide. A bracket [infeasible, feasible] narrowed by regula falsi
    (Illinois) to ``EXACT_TOLERANCE``; the answer is its feasible end, checked."""
    def excess(duration: float) -> float:
        return law_ratio(problem, path, law, duration, times) - 1.0 + EXACT_MARGIN

    f_low = excess(low)
    if f_low <= 0.0:
        return low
    f_high, answer = excess(high), high
    for k in range(EXACT_RAISES):
        if f_high <= 0.0:
            break
        # the rows' answer at the limit to round-off (their tangents exact there, the force
        # terms interpolated along the path): a little longer, as the limits' check asks
        low, f_low = high, f_high
        high *= 1.0 + EXACT_MARGIN * 4.0**k
        f_high = excess(high)
    if f_high > 0.0:        # (slower is not always within: the rows' answer, as it was)
        return answer
    side = 0
    for _ in range(EXACT_STEPS):
        if high - low <= EXACT_TOLERANCE * high:
            break
        width = high - low
        if math.isfinite(f_low):
            trial = (low * f_high - high * f_low) / (f_high - f_low)
            # keep the trial inside the bracket, away from its ends (round-off, flat sides)
            trial = min(max(trial, low + 0.02 * width), high - 0.02 * width)
        else:       # an unbounded ratio (a valve that cannot move its rod): no slope, bisect
            trial = low + 0.5 * width
        f_trial = excess(trial)
        if f_trial > 0.0:
            low, f_low = trial, f_trial
            if side == -1:
                f_high *= 0.5
            side = -1
        else:
            high, f_high = trial, f_trial
            if side == 1:
                f_low *= 0.5
            side = 1
    return high
