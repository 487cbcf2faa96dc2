"""The shortest plan along the path within rod speed (by direction), acceleration and jerk limits.

TOPP-RA's plans switch the rod accelerations in steps (infinite jerk), which a valve-controlled
cylinder cannot follow and which excites the oil column. Here each segment's time law s(t) has
constant s''' on N intervals and least duration under |rod jerk| <= ``max_jerk`` as well
(``planning.optimisation.jerk_limited``: CasADi and Ipopt, one solver built per interval count
for every path). The law is then re-checked on the exact path by its exact peaks
(``peaks.motion_peaks``, the rod jerk's by a root of the rod snap between the knots and each
side of every knot, where the jerk jumps): from rest it is stretched uniformly by the exact
factor that brings every peak within its limit (rates ~ 1/T, accelerations ~ 1/T^2, jerks ~
1/T^3); from a moving state, where a stretch would change the boundary rates, its rows sit at
nearly the limits (the state may be a previous plan's, braking on a limit to stop by the path's
end) and it is solved again with the rows of each interval where a peak crossed its limit
tightened by what was seen, from a guess as long as TOPP-RA's law from that state allows. Pump
flow is met by the stretch from rest and by a wider margin from a moving state (not a row of
the NLP). A planned load's
dynamic limits (cylinder force, valve capacity) are rows of the NLP, from
``planning.constraints`` (``frozen_rows``), and re-checked on the law's dense grid.

A moving start or end (joint or rod rates, and a start jerk) becomes path rates
(``boundary.path_rates``): the plan then starts in exactly that state, a replan from a previous
plan's state is continuous in position, velocity, acceleration and jerk.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from planning.constraints.rod_jerk import RodJerk
from planning.errors import Infeasible, SolverFailed
from planning.interpolation.time_laws import QuinticLaw
from planning.paths.prepared import derived
from planning.planners.boundary import check_boundary_state, end_poses, path_rates
from planning.planners.diagnostics import JerkSolverReport, PlanDiagnostics
from planning.planners.duration_floor import refuse_beyond_max_duration
from planning.planners.load_limits import path_rows
from planning.planners.path_following import (Segment, law_peaks, law_stretch,
                                              path_coefficients, plan_segments, unit_peaks)
from planning.planners.peaks import cylinder_peaks
from planning.planners.problem import CylinderPeaks, PlanProblem, PlanResult
# TOPP-RA's geometric paths, the same for the same problem (the line or C4 spline through joint
# waypoints, each Cartesian segment's checked inverse kinematics)
from planning.planners.time_optimal import checked_paths, fastest_start_rate, start_too_fast
from planning.planners.sampling import rate_ratios, worst_peak

NAME = "jerk_limited"
MARGIN = 5e-3
"""Relative margin of the NLP's rows: they hold 99.5 % of each limit at knots and midpoints."""
ACCEPTED = 1.0 + 1e-9
"""Largest peak / limit returned."""
RESOLVES = 4
TIGHTENING_EXTRA = 2e-5
"""Relative: a moving start's rows of an interval where an exact peak crossed its limit are
tightened by that peak's ratio and this much more (``_segment``)."""
SUCCEEDED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


class CubicTimeLaw:
    """A ``PiecewiseCubic`` s(t) as a time law of ``path_following``: normalised to 1 s
    (d^k s / dtau^k = T^k s^(k)), its knots the switch times."""

    def __init__(self, law) -> None:
        self.law = law
        self.duration = law.duration
        self.edges = law.knots / law.duration
        self.switch_times = tuple(self.edges[1:-1])

    def unit(self, tau):
        # The interval is chosen in tau, against the switch times the peak search brackets
        # with: a tau one float inside a switch stays on its side (tau x T may round across
        # the knot, and the jerk jumps there).
        tau = np.clip(np.atleast_1d(np.asarray(tau, dtype=float)), 0.0, 1.0)
        i = np.clip(np.searchsorted(self.edges, tau, side="right") - 1, 0,
                    self.law.jerk.shape[0] - 1)
        offset = np.clip((tau - self.edges[i]) * self.duration, 0.0, self.law.steps[i])
        return tuple(column[:, 0] * self.duration**k
                     for k, column in enumerate(self.law.evaluate_in(i, offset)))

    def unit_snap(self, tau):
        """d^4 s / dtau^4: 0, d^3 s / dtau^3 is constant between the knots (where the peak search of the
        rod jerk takes each side's own)."""
        return np.zeros(np.shape(tau))


def _series(machine, path):
    """The path's rod coefficient series, kept with a prepared path (presets and repeated
    paths)."""
    from planning.optimisation.jerk_limited import RodSeries
    return derived(path, "rod series", lambda: RodSeries.of(machine, path))


def exact_peaks(problem: PlanProblem, path, law) -> CylinderPeaks:
    """Rod peaks of a ``PiecewiseCubic`` time law on the exact path, the rod jerk with them,
    all found exactly (``unit_peaks`` with the jerk: each side of every knot, where the jerk
    jumps, and a root of the rod snap between)."""
    return unit_peaks(problem, path, CubicTimeLaw(law), jerk=True).scaled(law.duration)


def _peaks_by_interval(problem: PlanProblem, path, law) -> tuple[CylinderPeaks, np.ndarray]:
    """(``exact_peaks``, the exact peak / limit of each interval of ``law`` (N, 3, 3): rod
    speed (by direction), acceleration and jerk (``optimisation.jerk_limited.KINDS``) of each
    cylinder), from the same exact search (its maxima per piece: the law's intervals)."""
    found = law_peaks(problem, path, CubicTimeLaw(law), jerk=True)
    limits, duration = problem.limits, law.duration
    v = found.per_piece       # (N, 19) at 1 s: rod_signals' order, the flow reported once
    ratios = np.stack([np.maximum(v[:, 0:3] / limits.max_extend_speed,
                                  v[:, 3:6] / limits.max_retract_speed) / duration,
                       np.maximum(v[:, 6:9], v[:, 9:12]) / limits.max_acceleration / duration**2,
                       np.maximum(v[:, 13:16], v[:, 16:19]) / limits.max_jerk / duration**3],
                      axis=1)
    return cylinder_peaks(found.value).scaled(duration), ratios


def _ratios(peaks: CylinderPeaks, limits) -> tuple[float, float, float, str]:
    """(rate, acceleration, jerk ratio to the limits, a phrase naming the worst)."""
    rate, acceleration, rate_reason, acceleration_reason = rate_ratios(peaks, limits)
    jerk, jerk_reason = worst_peak((RodJerk(limits),), peaks, 3)
    # the worst is the one a uniform slow-down must bring down most: ratios ~ 1/T, 1/T^2, 1/T^3
    reason = max([(rate, rate_reason), (math.sqrt(acceleration), acceleration_reason),
                  (jerk ** (1 / 3), jerk_reason)])[1]
    return rate, acceleration, jerk, reason


GUESS_POINTS = 201
"""Points of the rest-to-rest quintic at which its rod peaks are taken for the initial guess."""


def _guess_duration(problem: PlanProblem, series) -> float:
    """The rest-to-rest quintic's shortest duration (s) within the rod speed, acceleration and
    jerk limits, on ``GUESS_POINTS`` points of the path's rod series (a guess: the plan's
    peaks are searched exactly): the solver's initial guess and the scale of its objective."""
    limits = problem.limits
    s, s1, s2, s3 = (a[:, None] for a in QuinticLaw().unit(np.linspace(0.0, 1.0, GUESS_POINTS)))
    c1, c2, c3 = series.at(s[:, 0])
    speed = c1 * s1
    speed = np.maximum(speed / limits.max_extend_speed, -speed / limits.max_retract_speed)
    acceleration = np.abs(c2 * s1**2 + c1 * s2) / limits.max_acceleration
    jerk = np.abs(c3 * s1**3 + 3.0 * c2 * s1 * s2 + c1 * s3) / limits.max_jerk
    return max(float(np.max(speed)), float(np.max(acceleration)) ** 0.5,
               float(np.max(jerk)) ** (1 / 3), 1e-3)


def _boundaries(problem: PlanProblem, paths) -> list:
    from planning.optimisation.jerk_limited import Boundary

    b = problem.boundary
    start = path_rates(paths[0][0], 0.0, b.start_velocity, b.stated_acceleration("start"),
                       b.start_jerk)
    end = path_rates(paths[-1][0], 1.0, b.end_velocity, b.stated_acceleration("end"), end="end")
    held = b.start_jerk is not None     # not given: free at the start, as at any knot
    out = []
    for i in range(len(paths)):
        first, last = i == 0, i == len(paths) - 1
        out.append(Boundary(start[:2] if first else (0.0, 0.0), end[:2] if last else (0.0, 0.0),
                            start[2] if first else 0.0, hold=held or not first))
    return out


MOVING_GUESS_STRETCH = 1.2
"""The initial guess's duration from a moving state over TOPP-RA's from it (``kinematic_law``):
the jerk-limited plan is longer. Over 90 replans from jerk-limited plans' own states onto the
rest of their paths (the joint move, levelling, digging; 5-98 % of the way; without and with
the start jerk), every one planned, no more than 0.035 % longer than the time left, in 1,698 /
1,769 iterations (1.0: 2,204 / 2,203, one 6 % too long). From the rest-to-rest quintic's
duration (the guess from rest: its start rate carries the quintic far past the path's end)
three found no plan and the others took 3,618 / 3,438 iterations, up to 6 % too long."""


def _moving_guess_duration(problem: PlanProblem, path, series, boundary) -> float:
    """The initial guess's duration (s) from a moving state: ``MOVING_GUESS_STRETCH`` times
    TOPP-RA's time-optimal law from it (the rest-to-rest quintic's when TOPP-RA's grid finds the
    start rate too fast, within ``START_RATE_SLACK``: Ipopt decides those)."""
    from planning.planners.time_optimal import kinematic_law

    try:
        law = kinematic_law(problem, path, boundary.start[0], boundary.end[0])
    except Infeasible:
        return _guess_duration(problem, series)
    return MOVING_GUESS_STRETCH * law.duration


START_RATE_SLACK = 1e-2
"""Relative slack over TOPP-RA's fastest start rate before a jerk-limited start is refused
there: its controllable set is taken on a grid, and a start within the slack is Ipopt's to
decide."""


def _check_start_rate(problem: PlanProblem, paths, boundaries) -> None:
    """``Infeasible`` naming ``start_velocity`` when the start path rate is over the fastest
    one from which the first segment can be followed at all (``fastest_start_rate``: the
    jerk-limited plan has every limit TOPP-RA has, and the jerk's besides)."""
    rate = boundaries[0].start[0]
    fastest = fastest_start_rate(problem, paths[0][0], boundaries[0].end[0])
    if rate > fastest * (1.0 + START_RATE_SLACK):
        raise start_too_fast(rate, fastest)


def _start_jerk_not_held(problem: PlanProblem, why: str) -> Infeasible:
    """The answer when a given start jerk cannot be held for the first interval."""
    from planning.optimisation.jerk_limited import HELD_JERK_TIME

    jerk = problem.boundary.start_jerk
    return Infeasible(
        f"start_jerk {np.round(jerk, 6).tolist()} rad/s^3 cannot be held for the first "
        f"{HELD_JERK_TIME * 1e3:g} ms within the rod limits from this state ({why}); leave "
        "start_jerk out to let the jerk change at the start, as at any knot of the plan",
        field="start_jerk", value=jerk.tolist(), limit=problem.limits.max_jerk.tolist())


HELD_POINTS = 5
"""Points of the held first interval (0.1 ms) at which its rod jerk is compared with the limit."""


def _held_jerk_ratio(problem: PlanProblem, path, law) -> float:
    """The largest rod jerk / limit over the held first interval of ``law`` (its jerk the given
    start jerk), by the exact jets at ``HELD_POINTS`` times: over 0.1 ms the rod jerk is all but
    linear in time."""
    from planning.optimisation.jerk_limited import rod_path_derivatives

    t = np.linspace(law.knots[0], law.knots[1], HELD_POINTS)
    s, sd, sdd, sddd = (c[:, 0] for c in law.evaluate(t))
    sddd = np.full_like(s, law.jerk[0, 0])      # the held interval's own, at its end too
    _length, c1, c2, c3 = rod_path_derivatives(problem.machine, path, s)
    jerk = c3 * sd[:, None]**3 + 3.0 * c2 * (sd * sdd)[:, None] + c1 * sddd[:, None]
    return float(np.max(np.abs(jerk) / problem.limits.max_jerk))


TIGHT_MARGIN = 1e-4
"""Relative margin of the kinematic rows of a moving start's plan (the exact re-check tightens
the rows of an interval where a peak between them crosses a limit; the dynamic rows keep
``MARGIN``). Wider ones save re-solves but lose replans from a plan's own braking states
(``benchmarks.jerk_limited --own-replans``): 5e-4 one 6.8 % longer than the time left, 1e-3 no
plan from 98 % of the joint move; 1e-4 plans all 90 within 0.035 %."""
SHARES = (0.0, 0.5, 0.75, 0.9, 1.0)
"""Shares of a moving start's path acceleration through which its plan is continued, each solve
starting from the last one's solution, when none was found from the start itself."""
ACCELERATION_STEPS = 2
"""Bisection steps between the last share planned and the first not, for the ``limit`` of the
422 when the start's own acceleration cannot be planned from."""


def _continued(problem: PlanProblem, path, series, guess, boundary, duration, deadline, load,
               report, status):
    """The solution from a moving start that Ipopt found no plan from, continued from the same
    start without its path acceleration through ``SHARES`` of it (each solve from the last
    one's solution), at ``TIGHT_MARGIN``: near the edge of what the jerk limits can still turn
    round and stop by the path's end the rows' margin alone may leave no plan (F2: a start at
    95 % of a rod's acceleration limit), and the quintic guess lies far from the one there is.
    ``Infeasible`` naming ``start_acceleration``, the largest share of it found as the
    ``limit``, when none reaches it; ``SolverFailed`` when none is found even without it."""
    from planning.optimisation.jerk_limited import solve

    rate, path_acceleration = boundary.start

    def attempt(share, initial):
        trial = replace(boundary, start=(rate, path_acceleration * share))
        found = solve(series, problem.limits, trial, guess, duration, TIGHT_MARGIN, deadline,
                      load=load, initial=initial)
        report["iterations"] += found.iterations
        report["solve_time"] += found.solve_time
        return found if found.status in SUCCEEDED else None

    why = (f"no jerk-limited plan was found from this state that keeps every rod within its "
           f"speed, acceleration and jerk limits to the path's end (Ipopt: {status}): the rod "
           "jerk limits cannot turn the motion round in time")
    last, low = None, 0.0
    for share in SHARES if path_acceleration else (0.0,):
        found = attempt(share, None if last is None else last.x)
        if found is None:
            break
        last, low = found, share
    else:
        return last
    if last is None:    # not even from less acceleration: the optimiser's failure, no claim
        # (a braking start is harder with less of it: FINDINGS F17)
        raise SolverFailed(f"the jerk-limited optimiser stopped without a plan from this moving "
                           f"state (Ipopt: {status}), also with none of its path acceleration",
                           field="method", value=NAME)
    high = share
    for _ in range(ACCELERATION_STEPS):
        middle = (low + high) / 2.0
        found = attempt(middle, last.x)
        last, low, high = (found, middle, high) if found is not None else (last, low, middle)
    _q, q_s, q_ss = (d[0] for d in path.derivatives(np.array([0.0]), order=2)[:3])
    largest = q_ss * rate**2 + q_s * path_acceleration * low     # rad/s^2, along the path
    raise Infeasible(
        f"start_acceleration: {why}; one is found from {low:.4g} of this start's acceleration "
        f"along the path, {np.round(largest, 6).tolist()} rad/s^2 (the limit)",
        field="start_acceleration", value=problem.boundary.start_acceleration.tolist(),
        limit=largest.tolist())


def _segment(problem: PlanProblem, path, tip_path, boundary, duration, deadline) -> tuple:
    """(time law, its exact peaks, report, its shape's shortest duration (s) under the dynamic
    limits: ``law_stretch``) of one segment: the shortest, or one lasting ``duration`` (s, a
    moving segment with a given total duration)."""
    from planning.optimisation.jerk_limited import solve

    series = _series(problem.machine, path)
    guess = _guess_duration(problem, series) if boundary.at_rest else \
        _moving_guess_duration(problem, path, series, boundary)
    coefficients = path_coefficients(problem, path)
    load = path_rows(problem, path, coefficients, tip_path)
    # From rest the plan is scaled onto its binding limit afterwards, so its rows keep a margin
    # for the peaks between them. From a moving state no scaling is available, and the state
    # may be a previous plan's, riding a limit to brake by the path's end (FINDINGS F17): the
    # rows at nearly the limits, tightened only where the exact peaks cross one.
    margin = MARGIN if boundary.at_rest else TIGHT_MARGIN
    load_margin = MARGIN
    report = {"iterations": 0, "solve_time": 0.0, "build_time": 0.0,
              "start_jerk_held": boundary.holds_jerk}
    initial = multipliers = tightening = None
    for attempt in range(RESOLVES + 1):
        solution = solve(series, problem.limits, boundary, guess, duration, margin, deadline,
                         load=load, initial=initial, tightening=tightening,
                         load_margin=load_margin, multipliers=multipliers)
        report["iterations"] += solution.iterations
        report["solve_time"] += solution.solve_time
        report["build_time"] += solution.build_time
        report["status"] = solution.status
        if (solution.status not in SUCCEEDED and not boundary.at_rest
                and not boundary.holds_jerk and initial is None):
            solution = _continued(problem, path, series, guess, boundary, duration, deadline,
                                  load, report, solution.status)
            margin = TIGHT_MARGIN
            report["status"] = solution.status
        if solution.status not in SUCCEEDED:
            if boundary.holds_jerk:     # a given start jerk (only a given one is held)
                # a start at a limit with the jerk pushing past it cannot hold that jerk
                raise _start_jerk_not_held(problem, f"Ipopt: {solution.status}")
            if duration is not None:
                raise Infeasible(f"no jerk-limited plan of {duration:.4f} s from this boundary "
                                 f"state keeps the rods within their limits (Ipopt: "
                                 f"{solution.status})", field="duration", value=duration)
            raise SolverFailed(f"the jerk-limited optimiser stopped without a plan: Ipopt "
                               f"status {solution.status} after {solution.iterations} "
                               "iterations", field="method", value=NAME)
        law = solution.law
        peaks, by_interval = _peaks_by_interval(problem, path, law)
        rate, acceleration, jerk, reason = _ratios(peaks, problem.limits)
        kinematic = max(rate, math.sqrt(acceleration), jerk ** (1 / 3))
        # every local maximum of the dynamic limits that could set a duration over the
        # kinematic one refined: the value holds for the law at any duration from there on
        load_stretch = law_stretch(problem, path, CubicTimeLaw(law), tip_path,
                                   law.duration * kinematic)
        dynamic = load_stretch / law.duration
        factor = max(kinematic, dynamic)
        if boundary.at_rest:
            # From rest, every uniform scaling of the law in time is a plan with the same
            # boundary states: the law at the exact factor that brings its binding peak onto its
            # limit, faster than the rows' margin left it (below 1) or slower where a peak
            # between the rows crossed one (above).
            factor *= 1.0 + 1e-9
            report["stretch"], report["margin"] = factor, margin
            return law.stretched(factor), peaks.scaled(factor), report, load_stretch
        report["stretch"], report["margin"] = 1.0, margin
        # the ratios themselves, not their roots: an acceleration ratio of 1 + 2e-9 has a
        # square root within ACCEPTED
        if max(rate, acceleration, jerk, dynamic) <= ACCEPTED:
            return law, peaks, report, load_stretch
        if boundary.holds_jerk and _held_jerk_ratio(problem, path, law) > ACCEPTED:
            # the held start jerk is over its limit within the held interval itself (a jerk
            # at its limit pushed past it by the path): no margin elsewhere changes that
            raise _start_jerk_not_held(problem, reason)
        # A rod peak over its limit between the rows: the rows of that interval, kind and
        # cylinder, and of its neighbours (where the peak moves when they are tightened: one
        # re-solve instead of two on benchmarks.replan's), tightened by what was seen.
        over = np.where(by_interval > ACCEPTED, by_interval * (1.0 + TIGHTENING_EXTRA), 1.0)
        factor = over.copy()
        factor[1:] = np.maximum(factor[1:], over[:-1])
        factor[:-1] = np.maximum(factor[:-1], over[1:])
        tightening = (np.ones(by_interval.shape) if tightening is None else tightening) / factor
        # The pump flow (not a row: the rates' rows) or a planned load's dynamic limits (where
        # their rows' points did not settle) over: their rows' margin widened by what was seen.
        flow = (peaks.pump_flow / problem.limits.max_pump_flow
                if problem.limits.max_pump_flow is not None else 0.0)
        if flow > ACCEPTED:
            margin = _widened(margin, flow)
        if dynamic > ACCEPTED:
            load_margin = _widened(load_margin, dynamic)
        # the next solve warm from this one (its point and multipliers): only bounds change
        initial, multipliers = solution.x, solution.multipliers
    raise SolverFailed(f"after {RESOLVES} re-solves at tighter rows the jerk-limited plan from "
                       f"this moving state still finds {reason}", field="method", value=NAME)


def _widened(margin: float, ratio: float) -> float:
    """A rows' margin widened by a peak ``ratio`` (> 1) to its limit seen over it, and a little
    more (the peak moves with the rows)."""
    return 1.0 - (1.0 - margin) / (ratio * (1.0 + 1e-3)) + 1e-4


def _refuse_too_short(problem: PlanProblem, segments) -> None:
    """``Infeasible`` when the ``duration`` asked for (from rest) is shorter than the shortest
    plan, naming the limit the plan squeezed into it would break first (the rod jerk's too) and
    the shortest duration as the ``limit``."""
    shortest = sum(seg.shortest for seg in segments)
    if problem.duration >= shortest * (1.0 - 1e-12):
        return
    squeeze = problem.duration / shortest
    worst = (0.0, "")
    for seg in segments:
        duration = seg.shortest * squeeze
        rate, acceleration, jerk, reason = _ratios(seg.peaks.scaled(duration), problem.limits)
        worst = max(worst, (max(rate, math.sqrt(acceleration), jerk ** (1 / 3)), reason))
        dynamic = law_stretch(problem, seg.path, seg.law, seg.tip_path, duration) / duration
        if dynamic > worst[0]:
            worst = (dynamic, f"the planned load's cylinder force or valve capacity needs "
                              f"{dynamic:.4f} x that segment's {duration:.4f} s")
    raise Infeasible(
        f"duration {problem.duration:.4f} s is too short: {worst[1]}; the shortest feasible "
        f"duration is {math.ceil(shortest * 1e4) / 1e4:.4f} s", field="duration",
        value=problem.duration, limit=shortest)


def _travels(problem: PlanProblem, paths) -> np.ndarray:
    """Each segment's net rod travel (m, (K, 3)): every segment starts and ends at rest."""
    from planning.optimisation.jerk_limited import rod_path_derivatives

    return np.array([np.diff(rod_path_derivatives(problem.machine, path,
                                                  np.array([0.0, 1.0]))[0], axis=0)[0]
                     for path, _tip in paths])


def plan(problem: PlanProblem) -> PlanResult:
    """The jerk-limited shortest plan along ``problem.path`` (or, with ``duration``, the same
    stretched to it from rest, or solved for it from a moving state)."""
    deadline = time.perf_counter() + problem.budget_s
    paths = checked_paths(problem)
    boundaries = _boundaries(problem, paths)
    moving = not all(b.at_rest for b in boundaries)
    check_boundary_state(problem.machine, np.stack(end_poses(problem.machine, problem.path)),
                         problem.boundary, problem.limits, 1.0)
    if boundaries[0].start[0] > 0.0:     # as fast a start as no motion can follow: refused
        _check_start_rate(problem, paths, boundaries)     # before Ipopt wanders to its budget
    if not moving:      # refuse before any optimisation what no plan can do (Ipopt would wander)
        refuse_beyond_max_duration(problem.limits, _travels(problem, paths), jerk=True)
    shares = [None] * len(paths)
    if moving and problem.duration is not None:
        fastest = [_segment(problem, path, tip, b, None, deadline)[0].duration
                   for (path, tip), b in zip(paths, boundaries)]
        if problem.duration < sum(fastest) * (1.0 - 1e-12):
            raise Infeasible(f"duration {problem.duration:.4f} s is too short: the shortest "
                             f"jerk-limited plan from this state lasts {sum(fastest):.4f} s",
                             field="duration", value=problem.duration, limit=sum(fastest))
        shares = [problem.duration * d / sum(fastest) for d in fastest]
    segments, reports = [], []
    for (path, tip_path), boundary, share in zip(paths, boundaries, shares):
        law, peaks, report, load_stretch = _segment(problem, path, tip_path, boundary, share,
                                                    deadline)
        shape = CubicTimeLaw(law)
        segments.append(Segment(path, shape, law.duration, peaks.scaled(1.0 / law.duration),
                                tip_path, load_stretch=load_stretch))
        reports.append(JerkSolverReport(**report, duration=law.duration))
    if moving:      # the segments last their final durations already: no stretch
        problem = replace(problem, duration=None)
    elif problem.duration is not None:
        _refuse_too_short(problem, segments)
    result = plan_segments(problem, NAME, segments, PlanDiagnostics(solver=tuple(reports)))
    shortest = sum(fastest) if shares[0] is not None else result.shortest_duration
    # the summary's peaks, the rod jerk's too, are the returned motion's exact ones: each
    # segment's at 1 s scaled to its duration (``plan_segments``)
    return replace(result, shortest_duration=shortest)

