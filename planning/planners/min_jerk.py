"""Minimum jerk under the rod limits (CasADi + Ipopt, ``planning.optimisation``) as a planner.

Through joint waypoints the decision is the joint motion itself; along a Cartesian path it is the
time law s(t) on the exact path (the closed-form inverse kinematics of the path as a CasADi
expression, the same code the other methods evaluate with numpy). With ``duration`` given the
plan has the least integrated squared jerk in that time; without, it minimises
``time_weight`` T + the jerk integral. Line and parabola paths are solved as parametric families,
so a new path of a known kind reuses the built solver. Spline tip paths are not available here.
"""

from __future__ import annotations

import dataclasses
import time
from functools import lru_cache

import numpy as np

from planning.constraints import ForcePeaks
from planning.errors import BudgetExceeded, Infeasible, InvalidProblem, SolverFailed
from planning.kinematics.cylinders import cylinder_lengths
from planning.kinematics.tip import inverse_kinematics, tip_pose
from planning.machine.model import Machine
from planning.paths.joint_paths import TipFollowingPath, checked_tip_following_path
from planning.paths.tip_paths import LinePath, ParabolaPath
from planning.planners.diagnostics import OptimiserReport, PlanDiagnostics
from planning.planners.boundary import RATE_FIELDS, refuse_non_zero
from planning.planners.duration_floor import refuse_beyond_max_duration
from planning.planners.load_limits import (held_at_rest, motion_force_peaks, motion_rows,
                                           motion_stretch, path_rows)
from planning.planners.path_following import path_coefficients
from planning.planners.problem import (CylinderPeaks, JointPath, PlanProblem,
                                       PlanResult)
from planning.planners.quintic import validate_joint_waypoints
from planning.planners.sampling import assemble_result, sample_times
from planning.trajectory import JointTrajectory, PlanMotion

NAME = "min_jerk"
DENSE_PER_INTERVAL = 32
"""Grid points per interval that bracket the dynamic limits' and the forces' peaks before they
are refined (``load_limits.motion_stretch``, ``ForcePeaks.of_motion``): 768 a segment of 24
intervals, about a quintic segment's 1,000 (64 before: on the presets the same stretches to
1e-12 and the same force peaks to 1e-9, about 2 ms a plan less; even 4 keep the force peak of
``tests/planning/dynamics/test_exact_load_limits.py``)."""


@lru_cache(maxsize=8)
def _path_family(machine: Machine, kind: str):
    """q(s, p) for line or parabola tip paths with coefficients p: one function object per
    (machine, kind), so that its built solver is reused (at most 8: four machines' two kinds).

    p = (x0, y0, x1, y1, psi0, psi1, depth, turns2, turns3, turns4): ends (m), bucket angles (rad),
    parabola depth (m) and the whole turns (rad) that bring the angles into their ranges.
    """

    def q_of_s(s, p):
        start, end, angles = (p[0], p[1]), (p[2], p[3]), (p[4], p[5])
        tip = (LinePath(start, end, angles) if kind == "line"
               else ParabolaPath(start, end, p[6], angles))
        theta = inverse_kinematics(machine, *tip.pose(s))
        return [theta[j] - p[7 + j] for j in range(3)]

    return q_of_s


def _path_parameters(problem: PlanProblem, tip_path) -> tuple[str, np.ndarray]:
    if isinstance(tip_path, ParabolaPath):
        kind, depth = "parabola", tip_path.depth
    elif isinstance(tip_path, LinePath):
        kind, depth = "line", 0.0
    else:
        raise InvalidProblem("min_jerk plans lines and parabolas; for tip waypoints use "
                             "interpolation 'segments'", field="path.interpolation",
                             value="spline", limit=["segments"])
    following = checked_tip_following_path(problem.machine, tip_path)
    turns = following.positions(np.array([0.5]))[0] - np.stack(
        inverse_kinematics(problem.machine, *tip_path.pose(np.array([0.5]))), axis=-1)[0]
    parameters = np.array([*tip_path.start, *tip_path.end, *tip_path.bucket_angle, depth,
                           *(-turns)])
    return kind, parameters


def _load_rows(problem: PlanProblem, tip_path):
    """s -> the dynamic limits' rows along ``tip_path`` (None without them), for the NLP."""
    path = checked_tip_following_path(problem.machine, tip_path)
    return path_rows(problem, path, path_coefficients(problem, path), tip_path)


def _left(problem: PlanProblem, deadline: float) -> float:
    """Seconds left of the plan's budget before ``deadline`` (perf_counter), for the next solve:
    every solve of a plan shares one budget. ``BudgetExceeded`` when none is left."""
    left = deadline - time.perf_counter()
    if left <= 0.0:
        raise BudgetExceeded(f"min_jerk ran past its {problem.budget_s:g} s budget",
                             field="budget_s", value=problem.budget_s)
    return left


def _solve(problem: PlanProblem, duration: float | None, deadline: float,
           kinematic_fallback: bool = True):
    """One optimiser result per rest-to-rest segment, every solve within what is left of the
    plan's budget before ``deadline`` (perf_counter, s). Through joint waypoints with dynamic
    limits, the kinematic plan when Ipopt finds none under their rows (``kinematic_fallback``;
    else its ``Infeasible`` or ``SolverFailed``)."""
    # Imported here: planning.optimisation builds on planning.planners.problem, and casadi loads
    # only when this method is used.
    from planning.optimisation import (DEFAULT_PATH_INTERVALS, DEFAULT_TIME_WEIGHT,
                                       solve_joint_min_jerk, solve_path_min_jerk)
    from planning.optimisation.min_jerk import check_waypoint_count

    weight = problem.time_weight or DEFAULT_TIME_WEIGHT
    if isinstance(problem.path, JointPath):
        check_waypoint_count(len(problem.path.waypoints))   # before the spline's dense check
        validate_joint_waypoints(problem)

        def solve_joint(load):
            return [solve_joint_min_jerk(problem.machine, problem.path.waypoints, problem.limits,
                                         problem.boundary, duration, time_weight=weight,
                                         budget_s=_left(problem, deadline), load=load)]

        load = motion_rows(problem)
        waypoints = problem.path.waypoints
        lines = (waypoints[:-1, None] + np.linspace(0.0, 1.0, REST_CHECK_POINTS)[:, None]
                 * np.diff(waypoints, axis=0)[:, None]).reshape(-1, 3)
        if load is None or not held_at_rest(problem, lines):
            # with poses near the waypoints' lines beyond a relief at rest, Ipopt would only
            # prove the rows infeasible, slowly: the kinematic plan, then
            # ``_within_load_limits`` names the cylinder and the point (or slows it down)
            return solve_joint(None)
        try:
            return solve_joint(load)
        except (Infeasible, SolverFailed):
            if not kinematic_fallback:
                raise
            # No plan under the dynamic rows: the kinematic plan, then ``_within_load_limits``
            # names what no speed helps (gravity or soil beyond a relief), or slows it down.
            return solve_joint(None)
    refuse_non_zero(problem.boundary, RATE_FIELDS,
                    "min_jerk plans Cartesian paths from rest to rest (quintic, lspb, toppra and "
                    "jerk_limited plan them from a moving state)")
    families = [_path_parameters(problem, tip_path) for tip_path in problem.path.segments]
    loads = [_load_rows(problem, tip_path) for tip_path in problem.path.segments]
    # the same paths by numpy (the inverse kinematics' jets), for the motions and their checks
    paths = [checked_tip_following_path(problem.machine, tip_path).derivatives
             for tip_path in problem.path.segments]

    def solve_all(durations):
        return [solve_path_min_jerk(problem.machine, _path_family(problem.machine, kind),
                                    problem.limits, segment_duration, parameters=parameters,
                                    time_weight=weight, intervals=DEFAULT_PATH_INTERVALS,
                                    budget_s=_left(problem, deadline), load=load,
                                    derivatives=path)
                for (kind, parameters), segment_duration, load, path
                in zip(families, durations, loads, paths)]

    if duration is None or len(families) == 1:
        return solve_all([duration] * len(families))
    free = [result.duration for result in solve_all([None] * len(families))]
    return solve_all([duration * d / sum(free) for d in free])


def _dense_motion(result) -> tuple[PlanMotion, np.ndarray]:
    """(the motion of one optimised segment, the times (s) that bracket its dynamic limits'
    peaks: ``DENSE_PER_INTERVAL`` points per interval and both sides of every knot)."""
    knots = result.knots
    t = np.unique(np.concatenate([np.linspace(0.0, result.duration,
                                              DENSE_PER_INTERVAL * (knots.size - 1) + 1),
                                  np.nextafter(knots, 0.0), knots]))
    return (PlanMotion.of_piece(result.sample, result.duration, knots),
            np.clip(t, 0.0, result.duration))


REST_CHECK_POINTS = 51
"""Poses per segment of the waypoints' joint lines checked within the dynamic limits at rest
before the dynamic rows are planned through joint waypoints."""
LOAD_ATTEMPTS = 4
"""Solves at a longer duration that min_jerk tries to bring a plan from a moving boundary state
within the dynamic limits."""
BOUNDARY_FIELDS = ("start_velocity", "start_acceleration", "end_velocity", "end_acceleration")


def _load_factor(problem: PlanProblem, results) -> float:
    """The least uniform stretch (-) that brings the segments' motion within the dynamic limits,
    exactly where it is near 1 or above (``load_limits.motion_stretch``): <= 1 when it keeps
    them."""
    tips = ([None] * len(results) if isinstance(problem.path, JointPath)
            else list(problem.path.segments))
    return max(motion_stretch(problem, *_dense_motion(r), tip, floor=1.0)
               for r, tip in zip(results, tips))


def _within_load_limits(problem: PlanProblem, results, deadline: float):
    """The optimised segments brought within the dynamic limits, and the stretch that took.

    The optimiser holds the dynamic rows (``planning.constraints``) at its knots and interval
    middles only (through joint waypoints when the poses allow; the kinematic limits alone when
    Ipopt finds no plan under them). The motion is checked against them exactly; a plan over them
    from rest is replaced by the free-duration plan stretched uniformly in time by the exact
    factor the rows ask for (rest to rest, so the stretched plan keeps its boundary states; its
    jerk and time costs are rescaled), and with a ``duration`` given, stretched on to it (a
    shorter ``duration`` is ``Infeasible``). From a moving state a stretch would change the
    boundary rates: the optimiser is run again at the longer duration that stretch asks for
    (``_moving_within_load_limits``)."""
    factor = _load_factor(problem, results)
    if factor <= 1.0:
        return results, factor
    total = sum(r.duration for r in results)
    if not problem.boundary.at_rest:
        return _moving_within_load_limits(problem, results, factor, deadline)
    if problem.duration is not None:
        results = _solve(problem, None, deadline)
        factor = max(motion_stretch(problem, *_dense_motion(r), floor=1.0) for r in results)
        total = sum(r.duration for r in results)
    shortest = total * max(factor, 1.0) * (1.0 + LOAD_STRETCH_MARGIN)
    if problem.duration is not None and problem.duration < shortest * (1.0 - 1e-9):
        raise Infeasible(
            f"duration {problem.duration:.4f} s is too short for min_jerk at this load: the "
            f"cylinder force or valve capacity needs at least {shortest:.4f} s",
            field="duration", value=problem.duration, limit=shortest)
    factor = (problem.duration if problem.duration is not None else shortest) / total
    return [dataclasses.replace(r, motion=r.motion.stretched(factor),
                                peaks=r.peaks.scaled(factor),
                                time_stretch=r.time_stretch * factor,
                                jerk_cost=r.jerk_cost * factor**-5,
                                time_cost=r.time_cost * factor,
                                shortest_duration=(r.shortest_duration or r.duration) * shortest
                                / total) for r in results], factor


LOAD_STRETCH_MARGIN = 1e-6
"""Relative extra on the exact stretch, so the stretched peak lands inside its limit."""


def _moving_within_load_limits(problem: PlanProblem, results, factor: float, deadline: float):
    """Segments from a moving boundary state over the dynamic limits by ``factor``, solved
    again at the duration that factor asks for (the boundary rates kept), up to
    ``LOAD_ATTEMPTS`` times; the plan and its duration over the first one's. A ``duration``
    given is not lengthened: ``Infeasible`` naming it; no plan after the attempts:
    ``Infeasible`` naming the boundary field given."""
    first = total = sum(r.duration for r in results)
    if problem.duration is not None:
        raise Infeasible(
            f"duration {problem.duration:.4f} s is too short for min_jerk from this boundary "
            f"state at this load: the {total:.4f} s plan breaks the cylinder force or valve "
            f"capacity (a uniform stretch would need {total * factor:.4f} s, which changes the "
            f"boundary rates; try a longer duration)", field="duration", value=problem.duration,
            limit=total * factor)
    for _ in range(LOAD_ATTEMPTS):
        total *= factor * (1.0 + LOAD_STRETCH_MARGIN)
        try:
            results = _solve(problem, total, deadline, kinematic_fallback=False)
        except Infeasible as error:     # shorter than the fastest plan the optimiser finds
            if error.field != "duration" or not error.limit or error.limit <= total:
                break
            factor = error.limit / total
            continue
        except SolverFailed:
            break
        factor = _load_factor(problem, results)
        if factor <= 1.0:
            return [dataclasses.replace(r, shortest_duration=None) for r in results], total / first
    given = next(name for name in BOUNDARY_FIELDS if np.any(getattr(problem.boundary, name)))
    raise Infeasible(
        f"min_jerk found no plan within the cylinder force and valve capacity at this load from "
        f"this {given} (the {total:.4f} s plan still asks for {factor:.4f} x longer)",
        field=given, value=getattr(problem.boundary, given).tolist(), limit=total * factor)


def _check_reasonable(problem: PlanProblem) -> None:
    """Refuse, before any optimisation, limits so tight that no plan of at most ``MAX_DURATION``
    exists (``duration_floor``, of the rods' net travel between the path's ends). Ipopt would
    only wander on such problems."""
    if problem.boundary.at_rest:
        if isinstance(problem.path, JointPath):
            ends = problem.path.waypoints[[0, -1]]
        else:
            ends = np.stack([TipFollowingPath(problem.machine, problem.path.segments[i])
                             .positions(np.array([s]))[0] for i, s in ((0, 0.0), (-1, 1.0))])
        refuse_beyond_max_duration(problem.limits,
                                   np.diff(cylinder_lengths(problem.machine, ends), axis=0))


def plan(problem: PlanProblem) -> PlanResult:
    """Minimum-jerk plan along ``problem.path``."""
    deadline = time.perf_counter() + problem.budget_s
    _check_reasonable(problem)
    results, load_factor = _within_load_limits(
        problem, _solve(problem, problem.duration, deadline), deadline)
    durations = [result.duration for result in results]
    duration = sum(durations)
    starts = np.concatenate([[0.0], np.cumsum(durations)])
    t = sample_times(problem, duration)
    motion = PlanMotion(starts, tuple(r.sample for r in results),
                        tuple(r.knots for r in results))
    joints = JointTrajectory.of(motion, t)
    index = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(results) - 1)
    path_error = 0.0
    for i, result in enumerate(results):
        mask = index == i
        if not isinstance(problem.path, JointPath) and mask.any():
            s = result.motion.time_law.evaluate(t[mask] - starts[i])[0][:, 0]
            wanted = np.stack(problem.path.segments[i].pose(s), axis=-1)
            reached = tip_pose(problem.machine, joints.q[mask])
            path_error = max(path_error, float(np.max(np.hypot(*(reached - wanted)[:, :2].T))))
    shortest = [result.shortest_duration for result in results]
    solver = tuple(OptimiserReport(r.status, r.iterations, r.solve_time, r.build_time,
                                   r.jerk_cost, r.time_cost, r.time_weight, r.intervals,
                                   r.time_stretch) for r in results)
    diagnostics = PlanDiagnostics(
        segment_durations=tuple(durations), solver=solver,
        jerk_cost=sum(r.jerk_cost for r in results), time_cost=sum(r.time_cost for r in results),
        switch_times=tuple(float(x) for r, start in zip(results, starts)
                           for x in start + r.knots[1:-1]),
        max_path_error=None if isinstance(problem.path, JointPath) else path_error,
        load_stretch=load_factor or None)
    force_peaks = None
    if problem.load is not None:
        force_peaks = ForcePeaks.worst([motion_force_peaks(problem, *_dense_motion(r))
                                        for r in results])
    return assemble_result(
        NAME, problem, joints,
        shortest_duration=sum(shortest) if all(s is not None for s in shortest) else None,
        # each segment's exact peaks, from its dense re-check (``optimisation.checks``), scaled
        # exactly where it was stretched uniformly since
        peaks=CylinderPeaks.worst([r.peaks for r in results]),
        diagnostics=diagnostics, force_peaks=force_peaks)
