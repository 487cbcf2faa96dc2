"""The paper's quintic time law (18)-(21), within the rod limits.

On a Cartesian path, s(t) is the rest-to-rest quintic of (18)-(21) along the exact path (see
``path_following``). Through joint waypoints the rest of this docstring applies.

Segment durations are shared out in proportion to the largest rod travel of each segment divided
by that rod's speed limit, then scaled together to the total duration. Rest-to-rest, a plan's rod
speeds scale exactly with 1/T and its rod accelerations with 1/T^2 (the geometric path does not
change), so the shortest duration follows in closed form from one dense evaluation. With non-zero
boundary velocities or accelerations the shape changes with T; the shortest duration is then
found by a root of the excess over the limits (Brent's method, from the rest-to-rest duration),
on a coarse grid first and the dense check at its answer. Every search stops at the plan's
budget (``BudgetExceeded``).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from planning.errors import BudgetExceeded, Infeasible, Unreachable
from planning.interpolation.quintic import QuinticSpline
from planning.interpolation.time_laws import MovingQuinticLaw, QuinticLaw
from planning.kinematics.cylinders import cylinder_lengths
from planning.kinematics.tip import ANGLE_ROUND_OFF
from planning.machine.model import JOINTS
from planning.paths.joint_paths import check_joint_waypoints, checked_tip_following_path
from planning.planners.boundary import (check_boundary_state, moving_field, path_rates,
                                       shortest_by_root)
from planning.planners.diagnostics import PlanDiagnostics
from planning.planners.load_limits import (grid_rows, motion_force_peaks, motion_reason,
                                           motion_stretch)
from planning.planners.load_limits import law_stretch as exact_law_stretch
from planning.planners.path_following import GRID_MARGIN
from planning.planners.path_following import MARGIN as PATH_MARGIN
from planning.planners.path_following import (Segment, dense_times, full_coefficients,
                                              law_stretch, path_coefficients, plan_segments,
                                              unit_peaks)
from planning.planners.peaks import motion_peaks
from planning.planners.problem import (MAX_DURATION, BoundaryState, CartesianPath, CylinderPeaks,
                                       PlanProblem, PlanResult)
from planning.planners.sampling import (assemble_result, limit_ratio, rate_peaks, sample_times,
                                       shortest_by_scaling)
from planning.trajectory import JointTrajectory, PlanMotion

NAME = "quintic"
DENSE_POINTS_PER_SEGMENT = 200
"""Grid points per segment that bracket the peaks before they are refined exactly."""
LOAD_POINTS_PER_SEGMENT = 1000
"""Grid points per segment that bracket the dynamic limits' peaks before they are refined
(``load_limits.motion_stretch``), and where the summary's force peaks are taken besides the
samples' refined ones."""
SEARCH_POINTS_PER_SEGMENT = 40
"""Grid points per segment of a moving start's duration search (the rod peaks refined from
them as the dense check's; the dynamic limits on them), before the dense check at its answer."""
MARGIN = 1e-9
"""Relative margin on the rod limits: the peaks are exact, so only round-off."""
FEASIBLE_RATIO = 1.0 - MARGIN / 2
"""Largest peak/limit ratio (the exact peaks) that counts as within the limits."""


def _segment_fractions(problem: PlanProblem) -> np.ndarray:
    waypoints = problem.path.waypoints
    lengths = cylinder_lengths(problem.machine, waypoints)
    effort = np.max(np.abs(np.diff(lengths, axis=0)) / problem.limits.max_speed, axis=1)
    return effort / effort.sum()


def validate_joint_waypoints(problem: PlanProblem) -> None:
    """Waypoints inside the joint ranges, and no two consecutive ones equal
    (``joint_paths.check_joint_waypoints``)."""
    check_joint_waypoints(problem.machine, problem.path.waypoints)


def _spline(problem: PlanProblem, fractions: np.ndarray, duration: float) -> QuinticSpline:
    knots = duration * np.concatenate([[0.0], np.cumsum(fractions)])
    knots[-1] = duration
    b = problem.boundary
    return QuinticSpline(knots, problem.path.waypoints, b.start_velocity, b.start_acceleration,
                         b.end_velocity, b.end_acceleration)


def _range_violation(problem: PlanProblem, highest, lowest, t_highest,
                     t_lowest) -> Unreachable | None:
    """An error naming the earliest exact extremum of the motion outside a joint range, or None
    (``highest``, ``lowest``: each joint's largest and smallest angle, rad, at those times, s)."""
    low, high = problem.machine.joint_limits[:, 0], problem.machine.joint_limits[:, 1]
    outside = [(t_highest[j], j, highest[j]) for j in range(3)
               if highest[j] > high[j] + ANGLE_ROUND_OFF]
    outside += [(t_lowest[j], j, lowest[j]) for j in range(3)
                if lowest[j] < low[j] - ANGLE_ROUND_OFF]
    if not outside:
        return None
    t, j, value = min(outside)
    return Unreachable(
        f"the quintic through these waypoints leaves the {JOINTS[j]} joint range "
        f"[{low[j]:.6f}, {high[j]:.6f}] rad at t = {t:.4f} s ({value:.6f} rad): "
        f"move the waypoints inward or add one where it overshoots",
        field="path.waypoints", value=float(value), limit=[float(low[j]), float(high[j])])


def _dense_check(problem: PlanProblem, spline: QuinticSpline,
                 points: int = DENSE_POINTS_PER_SEGMENT,
                 load_points: int | None = None, reason: bool = True, exact: bool = True):
    """(peaks, ratio, reason, joint-range error or None), the peaks of the spline's motion found
    exactly (``peaks.motion_peaks``: ``points`` per segment refined around each maximum), and
    so the dynamic limits' (``load_limits.motion_stretch``: ``load_points`` per segment, by
    default ``LOAD_POINTS_PER_SEGMENT``, refined around each maximum that could set the ratio;
    ``exact`` False: the grid's, for a search); ``reason`` False: no phrase (None)."""
    motion = spline_motion(spline)
    peaks, range_error = _kinematic_check(problem, motion, points)
    ratio, phrase = limit_ratio(peaks, problem.limits)
    t = _load_times(spline, load_points)
    # exact where it could set the ratio (a coarse search's only at its answer: ``exact``)
    load_ratio = motion_stretch(problem, motion, t,
                                floor=math.sqrt(max(ratio, 0.0)) if exact else None) ** 2
    if load_ratio > ratio:     # the dynamic limits' rows (value over bound), at their peak
        ratio, phrase = load_ratio, reason and motion_reason(problem, motion, t)
    return peaks, ratio, phrase if reason else None, range_error


def _kinematic_check(problem: PlanProblem, motion: PlanMotion, points: int):
    """(the rod peaks of ``motion``, found exactly, and its joint-range error or None)."""
    found = motion_peaks(problem.machine, motion, points, joints=True)
    return found.rods, _range_violation(problem, found.highest, found.lowest, found.t_highest,
                                        found.t_lowest)


def spline_motion(spline: QuinticSpline) -> PlanMotion:
    """The spline as a plan's motion, smooth between its knots."""
    return PlanMotion.of_piece(spline.states, spline.duration, spline.knots)


def _load_times(spline: QuinticSpline, points: int | None = None) -> np.ndarray:
    """``points`` (default ``LOAD_POINTS_PER_SEGMENT``) evenly spaced times (s) per segment of
    the spline, where the dynamic limits' peaks are bracketed."""
    points = points or LOAD_POINTS_PER_SEGMENT
    return np.linspace(0.0, spline.duration, points * (spline.knots.size - 1) + 1)


def _dense_force_peaks(problem: PlanProblem, spline: QuinticSpline):
    """Force and valve peaks of the spline's motion on the grid of ``_dense_check`` (None
    without a load)."""
    return motion_force_peaks(problem, spline_motion(spline), _load_times(spline))


def _unit_time_peaks(problem: PlanProblem, fractions: np.ndarray,
                     points: int = DENSE_POINTS_PER_SEGMENT) -> CylinderPeaks:
    """Rest-to-rest peaks of the plan stretched to 1 s; at duration T they are v/T and a/T^2."""
    peaks, range_error = _kinematic_check(problem, spline_motion(_spline(problem, fractions, 1.0)),
                                          points)
    if range_error is not None:
        raise range_error
    return peaks


def _within_budget(problem: PlanProblem, deadline: float) -> None:
    """``BudgetExceeded`` naming ``budget_s`` once ``deadline`` (perf_counter, s) has passed."""
    if time.perf_counter() > deadline:
        raise BudgetExceeded(f"the quintic's duration search for this moving start or end ran "
                             f"past its {problem.budget_s:g} s budget", field="budget_s",
                             value=problem.budget_s)


def _shortest_by_search(problem: PlanProblem, fractions: np.ndarray, deadline: float,
                        checked: dict) -> float:
    """The shortest duration (s) of the spline with the problem's boundary rates: a root of the
    excess over the limits from the rest-to-rest duration, on the coarse search grid (at a grid
    margin), then the dense check at its answer and on from there only if that one binds. A
    spline that leaves a joint range counts as over the limits. ``checked``: filled with the
    dense checks made, by duration (s), for the plan to reuse."""
    def excess(duration: float, dense: bool = False) -> float:
        _within_budget(problem, deadline)
        spline = _spline(problem, fractions, duration)
        try:
            if dense:
                checked[duration] = _dense_check(problem, spline)
                _peaks, ratio, _reason, range_error = checked[duration]
            else:
                _peaks, ratio, _reason, range_error = _dense_check(
                    problem, spline, SEARCH_POINTS_PER_SEGMENT, SEARCH_POINTS_PER_SEGMENT,
                    reason=False, exact=False)
        except Infeasible:
            # gravity and soil alone break a limit at a pose this duration's spline visits:
            # from a moving state the spline's shape changes with its duration, so another
            # duration may avoid that pose (none does: ``shortest_by_root`` says so)
            return 1.0
        if range_error is not None:
            return 1.0
        return ratio - (FEASIBLE_RATIO if dense else 1.0 - GRID_MARGIN)

    at_rest = replace(problem, boundary=BoundaryState())
    guess = shortest_by_scaling(_unit_time_peaks(at_rest, fractions, SEARCH_POINTS_PER_SEGMENT),
                                problem.limits, MARGIN)
    guess = max(guess, _load_shortest(at_rest, fractions, SEARCH_POINTS_PER_SEGMENT, None))
    what = "these boundary velocities and accelerations"
    name, given = moving_field(problem.boundary)     # what no duration fits
    shortest = shortest_by_root(excess, MAX_DURATION, what, given, field=name, guess=guess)
    if excess(shortest, dense=True) <= 0.0:
        return shortest
    return shortest_by_root(lambda duration: excess(duration, dense=True), MAX_DURATION, what,
                            given, field=name, guess=shortest)


def plan(problem: PlanProblem) -> PlanResult:
    """Quintic plan: through joint waypoints, or s(t) along a Cartesian path."""
    deadline = time.perf_counter() + problem.budget_s
    if isinstance(problem.path, CartesianPath):
        return _plan_cartesian(problem, deadline)
    validate_joint_waypoints(problem)
    check_boundary_state(problem.machine, problem.path.waypoints, problem.boundary,
                         problem.limits, FEASIBLE_RATIO)
    fractions = _segment_fractions(problem)
    if problem.boundary.at_rest:
        unit = _unit_time_peaks(problem, fractions)
        shortest = shortest_by_scaling(unit, problem.limits, MARGIN)
        load_shortest = _load_shortest(problem, fractions, floor=shortest)
        shortest = max(shortest, load_shortest)
        duration = problem.duration if problem.duration is not None else shortest
        peaks = unit.scaled(duration)
        ratio, reason = limit_ratio(peaks, problem.limits)
        load_ratio = (load_shortest / (1.0 + MARGIN) / duration) ** 2
        spline = _spline(problem, fractions, duration)
        if load_ratio > ratio:
            ratio, reason = load_ratio, motion_reason(problem, spline_motion(spline),
                                                      _load_times(spline))
    else:
        checked = {}
        shortest = _shortest_by_search(problem, fractions, deadline, checked)
        duration = problem.duration if problem.duration is not None else shortest
        spline = _spline(problem, fractions, duration)
        try:
            peaks, ratio, reason, range_error = (checked.get(duration)
                                                 or _dense_check(problem, spline))
        except Infeasible as error:     # a pose only this duration's spline visits
            ratio, reason, range_error = math.inf, error.message, None
        if range_error is not None:
            raise range_error
    if ratio > FEASIBLE_RATIO:
        # from a moving state the spline's shape changes with its duration: a longer one may
        # overshoot more, so a duration over the shortest can fail too
        what = "is too short" if duration < shortest else "breaks a limit from this moving state"
        raise Infeasible(
            f"duration {duration:.4f} s {what}: {reason}; the shortest feasible duration "
            f"is {math.ceil(shortest * 1e4) / 1e4:.4f} s", field="duration", value=duration,
            limit=shortest)

    motion = spline_motion(spline)
    return assemble_result(
        NAME, problem, JointTrajectory.of(motion, sample_times(problem, duration)),
        shortest_duration=shortest, peaks=peaks,
        diagnostics=PlanDiagnostics(segment_durations=tuple(np.diff(spline.knots).tolist())),
        force_peaks=_dense_force_peaks(problem, spline))


def _load_shortest(problem: PlanProblem, fractions: np.ndarray, points: int | None = None,
                   floor: float | None = 0.0) -> float:
    """The shortest rest-to-rest duration (s) under the dynamic limits: the exact stretch of the
    plan at 1 s where it could reach ``floor`` (s: the kinematic shortest; None: the grid's,
    for a search's guess) (``load_limits.motion_stretch``, from ``points`` per segment), 0
    without them."""
    spline = _spline(problem, fractions, 1.0)
    return motion_stretch(problem, spline_motion(spline), _load_times(spline, points),
                          floor=floor) * (1.0 + MARGIN)


def _plan_cartesian(problem: PlanProblem, deadline: float) -> PlanResult:
    """s(t) the quintic (21) on each segment of a Cartesian path, stopping between segments. From
    rest, every segment's shortest duration is exact by scaling; with a moving start or end, the
    first or last segment's quintic takes the path rates the boundary state implies
    (``boundary.path_rates``) and its shortest duration is searched for."""
    paths = [(checked_tip_following_path(problem.machine, tip_path), tip_path)
             for tip_path in problem.path.segments]
    b = problem.boundary
    if b.at_rest:
        law = QuinticLaw()
        segments = []
        for path, tip_path in paths:
            peaks = unit_peaks(problem, path, law)
            segments.append(Segment(path, law, shortest_by_scaling(peaks, problem.limits,
                                                                   PATH_MARGIN), peaks, tip_path))
        return plan_segments(problem, NAME, segments)
    start = path_rates(paths[0][0], 0.0, b.start_velocity, b.stated_acceleration("start"))[:2]
    end = path_rates(paths[-1][0], 1.0, b.end_velocity, b.stated_acceleration("end"),
                     end="end")[:2]
    ends = [(start if i == 0 else (0.0, 0.0), end if i == len(paths) - 1 else (0.0, 0.0))
            for i in range(len(paths))]
    exact = [{} for _ in paths]     # each segment's exact unit peaks by duration, as searched
    stretches = [{} for _ in paths]     # and its law's dynamic stretch by duration
    shortest = [_shortest_on_path(problem, path, tip_path, *rates, deadline, exact=found,
                                  stretches=stretched)
                for (path, tip_path), rates, found, stretched in zip(paths, ends, exact,
                                                                     stretches)]
    total = sum(shortest)
    duration = problem.duration if problem.duration is not None else total
    if duration < total * (1.0 - 1e-12):
        raise Infeasible(f"duration {duration:.4f} s is too short for this path within the rod "
                         f"limits; the shortest feasible duration is "
                         f"{math.ceil(total * 1e4) / 1e4:.4f} s", field="duration",
                         value=duration, limit=total)
    segments = []
    for (path, tip_path), rates, fastest, found, stretched in zip(paths, ends, shortest, exact,
                                                                 stretches):
        share = fastest if problem.duration is None else fastest * duration / total
        law = QuinticLaw() if rates == ((0.0, 0.0), (0.0, 0.0)) else MovingQuinticLaw(share,
                                                                                       *rates)
        peaks = found.get(share) if isinstance(law, MovingQuinticLaw) else None
        peaks = peaks if peaks is not None else unit_peaks(problem, path, law)
        if isinstance(law, MovingQuinticLaw) and duration >= total and not _moves_forward(law):
            raise Infeasible(f"over {duration:.4f} s the quintic from this boundary state would "
                             f"move backwards along the path: give a shorter duration (the "
                             f"shortest is {math.ceil(total * 1e4) / 1e4:.4f} s)",
                             field="duration", value=duration, limit=total)
        moving = isinstance(law, MovingQuinticLaw)
        segments.append(Segment(path, law, share, peaks, tip_path, moving=moving,
                                load_stretch=stretched.get(share) if moving else None))
    result = plan_segments(replace(problem, duration=None), NAME, segments)
    return replace(result, shortest_duration=total)


def _moves_forward(law) -> bool:
    """s' >= 0 and s within [0, 1] throughout (to round-off), on a dense grid."""
    s, rate = law.unit(np.linspace(0.0, 1.0, LOAD_POINTS_PER_SEGMENT + 1), order=1)
    return bool(np.all(rate >= -1e-12) and s.min() >= -1e-12 and s.max() <= 1.0 + 1e-12)


def _shortest_on_path(problem: PlanProblem, path, tip_path, start, end, deadline: float,
                      exact: dict | None = None, stretches: dict | None = None) -> float:
    """The shortest duration (s) of the quintic s(t) along ``path`` with path rates (s', s'')
    ``start`` and ``end``: by scaling from rest, else by search (the dynamic limits of a planned
    load included: ``plan_segments`` would stretch a segment that breaks them, and a moving
    law cannot be stretched), within the plan's budget (``deadline``, perf_counter s).
    ``exact``: filled with the exact unit peaks of the moving laws checked, by duration (s), for
    the plan to reuse; ``stretches`` likewise with their exact ``law_stretch``."""
    if start == (0.0, 0.0) and end == (0.0, 0.0):
        return shortest_by_scaling(unit_peaks(problem, path, QuinticLaw()), problem.limits,
                                   PATH_MARGIN)
    exact_peaks = {} if exact is None else exact
    stretched = {} if stretches is None else stretches
    # the search starts from the rest-to-rest quintic's shortest (its grid peaks: a guess)
    from_rest = shortest_by_scaling(_grid_peaks(problem, path, QuinticLaw()), problem.limits,
                                    PATH_MARGIN)

    forwards: dict = {}

    def moves_forward(law) -> bool:
        """``_moves_forward(law)``, once per duration (both excesses ask)."""
        if law.duration not in forwards:
            forwards[law.duration] = _moves_forward(law)
        return forwards[law.duration]

    def kinematic(duration: float, exact: bool = False, peaks: bool = True) -> float:
        """The largest peak over its limit, minus the allowed ratio (<= 0: feasible); 1 for a
        law that would move backwards. Without ``peaks``, -1 for one that moves forwards."""
        _within_budget(problem, deadline)
        law = MovingQuinticLaw(duration, start, end)
        if not moves_forward(law):
            return 1.0
        if not peaks:
            return -1.0
        if exact:
            if duration not in exact_peaks:
                exact_peaks[duration] = unit_peaks(problem, path, law)
            peaks = exact_peaks[duration]
        else:
            peaks = _grid_peaks(problem, path, law)
        ratio, _reason = limit_ratio(peaks.scaled(duration), problem.limits)
        return ratio - (FEASIBLE_RATIO if exact else 1.0 - GRID_MARGIN)

    grid_stretched: dict = {}
    coefficients = full_coefficients(problem.machine, path)
    rows = grid_rows(problem, path, coefficients)

    def dynamic(duration: float, exact: bool = False) -> float:
        """The planned load's least stretch over the duration, minus 1 (<= 0: feasible): for a
        search on the path's grid (the rows there taken once, ``grid_rows``; on the law's grid
        where they are not), or exact (kept for the plan): the same grid's local maxima that
        could reach the duration refined between its points (``load_limits.law_stretch``)."""
        found = stretched if exact else grid_stretched
        if duration not in found:
            _within_budget(problem, deadline)
            law = MovingQuinticLaw(duration, start, end)
            if rows is None:
                found[duration] = law_stretch(problem, path, law, tip_path,
                                              duration if exact else None)
            elif not moves_forward(law):
                found[duration] = 2.0 * duration     # (so is its kinematic excess)
            else:
                tau, rate, curvature = law.passing(rows.s)
                found[duration] = (rows.stretch(curvature, rate * rate) if not exact else
                                   exact_law_stretch(problem, path, law, coefficients, tau,
                                                     tip_path, duration,
                                                     (rows.rows, curvature, rate * rate)))
        return found[duration] * (1.0 + (MARGIN if exact else GRID_MARGIN)) / duration - 1.0

    # The search on the path's kept rod coefficients at a grid margin, then with the planned
    # load's limits (on the law's grid too) from its answer, longer: there the law's rod peaks
    # are not searched again (they fell below the limits as the duration grew; the exact check
    # below catches a law whose peaks rise again); the exact peaks and the exact dynamic
    # stretch (dearest) once at the answer, and on from there only when they bind. Each by a
    # root of the excess over the limits (Brent's method).
    what = "this moving start or end along the path"
    name, given = moving_field(problem.boundary)     # what no duration fits
    longest = MAX_DURATION
    shortest = shortest_by_root(kinematic, longest, what, given, field=name, guess=from_rest)
    if dynamic(shortest) > 0.0:
        shortest = shortest_by_root(
            lambda duration: max(kinematic(duration, peaks=duration < shortest),
                                 dynamic(duration)),
            longest, what, given, field=name, guess=shortest)
    for exact in (False, True):     # the dynamic limits exact once the grid's answer breaks them
        if kinematic(shortest, exact=True) <= 0.0 and dynamic(shortest, exact=exact) <= 0.0:
            if exact or dynamic(shortest, exact=True) <= 0.0:
                return shortest
            continue
        shortest = shortest_by_root(
            lambda duration: max(kinematic(duration, exact=True), dynamic(duration, exact)),
            longest, what, given, field=name, guess=shortest)
    return shortest


def _grid_peaks(problem: PlanProblem, path, law) -> CylinderPeaks:
    """Rod peaks of ``law`` stretched to 1 s on its dense grid, from the path's cached rod
    coefficients: cheap, for a search (the grid may miss a peak by ~1e-6 of it)."""
    s, s1, s2, _ = law.unit(dense_times(law))
    velocity, curvature = path_coefficients(problem, path).at(s)
    s1, s2 = s1[:, None], s2[:, None]
    return rate_peaks(problem.machine, velocity * s1, curvature * s1**2 + velocity * s2)
