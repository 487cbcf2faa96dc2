"""Planning along geometric paths: a time law s(t) on each segment of a joint path q(s).

A plan is a chain of segments, each a path q(s), s in [0, 1], traversed rest to rest by a time law
(``planning.interpolation.time_laws``). Joint motion follows by the chain rule::

    q'   = q_s s'
    q''  = q_ss s'^2 + q_s s''
    q''' = q_sss s'^3 + 3 q_ss s' s'' + q_s s'''

Each law is defined for 1 s; stretching segment i to duration T_i scales rod speeds by 1/T_i and
rod accelerations by 1/T_i^2, so each segment's shortest duration is exact, and a longer total
duration is reached by stretching every segment by the same factor.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.interpolate import CubicSpline

from planning.constraints import ForcePeaks, load_limits, rod_motion, side_times
from planning.dynamics.rod_forces import RodForceModel
from planning.errors import Infeasible, SolverFailed
from planning.kinematics.cylinders import cylinder_derivatives
from planning.kinematics.tip import tip_pose
from planning.paths.joint_paths import JointPathOfS, path_intervals
from planning.paths.prepared import JET_POINTS, derived, grid_jets
from planning.planners.diagnostics import PlanDiagnostics
from planning.planners.peaks import Peaks, cylinder_peaks, motion_peaks
from planning.planners.problem import CylinderPeaks, PlanProblem, PlanResult
from planning.planners.sampling import assemble_result, limit_ratio, sample_times
from planning.trajectory import CylinderTrajectory, JointStates, JointTrajectory, PlanMotion

DENSE_POINTS = 1000
"""Grid points per segment in normalised time that bracket every peak before it is refined
(``peaks.peaks_of``); more where the path has many intervals or the law many pieces."""
PATH_POINTS_PER_INTERVAL = 16
"""Grid points per smooth interval of the path (a spline's waypoint interval)."""
MIN_POINTS_PER_PIECE = 4
"""Grid points per piece of a time law at least (TOPP-RA's constant-s'' intervals are short)."""
MARGIN = 1e-9
"""Relative margin on the limits: peaks are exact (``peaks.peaks_of``), so only round-off."""
GRID_MARGIN = 1e-5
"""Relative margin on the limits still checked on a grid (``dense_times``): the dynamic ones."""
EXACT_WORTH = 1e-4
"""A segment's rows' stretch is searched down to what the exact dynamic limits allow
(``load_limits.exact_law_shortest``) only where it is longer than the segment's shortest by
more than this (relative): a smaller one costs more than it gains."""


@dataclass(frozen=True)
class Segment:
    """One rest-to-rest piece of a plan: a path, its time law, its shortest duration (s), and its
    rod peaks when stretched to 1 s (``unit_peaks``)."""

    path: JointPathOfS
    law: object
    shortest: float
    peaks: CylinderPeaks
    tip_path: object = None   # the tip path it follows, for the path error; None in joint space
    moving: bool = False      # it starts or ends moving: its law cannot be stretched in time
    load_stretch: float | None = None   # the law's ``law_stretch``, if known
    load_exact: bool = False    # ``load_stretch`` is the exact limits' (``exact_law_shortest``)
    load_safe: float | None = None
    """s: from this duration on the law holds its rows (so the limits) when it is stretched
    (TOPP-RA's exact law: from it on its first law is planned instead, ``time_optimal
    ._own_speed_solve``);
    below it, down to ``shortest``, only the exact check says (None: at every duration from
    ``shortest``, the rows decided it)."""
    dense_points: tuple | None = None   # the law's ``load_limits.dense_points``, if known


@dataclass(frozen=True, eq=False)
class PathCoefficients:
    """Rod rate per unit ds/dt and rod acceleration per unit (ds/dt)^2 along a path.

    Rod velocity = ``velocity`` s', rod acceleration = ``curvature`` s'^2 + ``velocity`` s''.
    Arrays (N, 3) over the (N,) grid ``s``; ``at(s)`` interpolates both between grid points
    (cubic: both are smooth in s; on the presets the interpolation is within 2e-12 relative of
    the linkage jets for rod rates on digging and within 5e-10 on levelling).
    """

    s: np.ndarray
    velocity: np.ndarray       # dL/dtheta * dq/ds, m per unit s
    curvature: np.ndarray      # d2L/dtheta2 (dq/ds)^2 + dL/dtheta d2q/ds2

    def at(self, s) -> tuple[np.ndarray, np.ndarray]:
        """(velocity, curvature) coefficients at (M,) values of s: (M, 3) each."""
        spline = self.__dict__.get("_spline")
        if spline is None:     # built on first use: toppra's grid needs only the grid values
            spline = CubicSpline(self.s, np.concatenate([self.velocity, self.curvature], axis=1))
            object.__setattr__(self, "_spline", spline)
        values = spline(np.clip(np.asarray(s, dtype=float), 0.0, 1.0))
        return values[:, :3], values[:, 3:]


COEFFICIENT_POINTS = JET_POINTS
"""Grid points in s at which a path's rod coefficients are evaluated, once per path."""


def full_coefficients(machine, path) -> PathCoefficients:
    """The path's rod coefficients on ``COEFFICIENT_POINTS`` evenly spaced values of s, kept
    with a prepared path."""
    def build() -> PathCoefficients:
        s, _, qs, qss, first, second = grid_jets(machine, path)
        return PathCoefficients(s, first * qs, second * qs**2 + first * qss)

    return derived(path, "coefficients", build)


def path_coefficients(problem: PlanProblem, path: JointPathOfS,
                      points: int = COEFFICIENT_POINTS) -> PathCoefficients:
    """The path's rod coefficients on ``points`` evenly spaced values of s (a sub-grid of the
    cached ``COEFFICIENT_POINTS`` grid when it divides it)."""
    full = full_coefficients(problem.machine, path)
    if points == COEFFICIENT_POINTS:
        return full                  # the kept object, with its interpolating spline
    stride, rest = divmod(COEFFICIENT_POINTS - 1, points - 1)
    if rest:
        s = np.linspace(0.0, 1.0, points)
        return PathCoefficients(s, *full.at(s))
    return PathCoefficients(full.s[::stride], full.velocity[::stride], full.curvature[::stride])


def _motion(path: JointPathOfS, law, duration: float, t):
    """((s, s', s''), (q, q', q'', q''')) at times t in [0, duration] of one segment."""
    s, s1, s2, s3 = law.unit(np.clip(np.asarray(t) / duration, 0.0, 1.0))
    sd, sdd, sddd = s1 / duration, s2 / duration**2, s3 / duration**3
    q, qs, qss, qsss = path.derivatives(s)
    rates = (s, sd, sdd)
    sd, sdd, sddd = sd[:, None], sdd[:, None], sddd[:, None]
    return rates, (q, qs * sd, qss * sd**2 + qs * sdd,
                   qsss * sd**3 + 3.0 * qss * sd * sdd + qs * sddd)


@dataclass(frozen=True, eq=False)
class SegmentMotion:
    """One segment of a plan as a piece of its ``PlanMotion``: ``path`` q(s) followed with
    ``law`` stretched to ``duration`` (s)."""

    path: JointPathOfS
    law: object
    duration: float

    def __call__(self, t) -> JointStates:
        """The joint motion at times ``t`` (s from the segment's start)."""
        return JointStates(*_motion(self.path, self.law, self.duration, t)[1])

    def with_snap(self, t) -> tuple[np.ndarray, ...]:
        """(q and its first four time derivatives, rad ... rad/s^4) at times ``t`` (s from the segment's start),
        for a law that gives its fourth derivative (``law.unit_snap``), by the chain rule on
        the path's fourth-order derivatives."""
        tau = np.clip(np.asarray(t) / self.duration, 0.0, 1.0)
        T = self.duration
        s, s1, s2, s3 = self.law.unit(tau)
        sd, sdd, sddd = (s1 / T)[:, None], (s2 / T**2)[:, None], (s3 / T**3)[:, None]
        sdddd = (self.law.unit_snap(tau) / T**4)[:, None]
        q, qs, qss, qsss, qssss = self.path.derivatives(s, order=4)
        return (q, qs * sd, qss * sd**2 + qs * sdd,
                qsss * sd**3 + 3.0 * qss * sd * sdd + qs * sddd,
                qssss * sd**4 + 6.0 * qsss * sd**2 * sdd
                + qss * (3.0 * sdd**2 + 4.0 * sd * sddd) + qs * sdddd)

    def path_rates(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(s, s' (1/s), s'' (1/s^2)) at times ``t`` (s from the segment's start)."""
        s, s1, s2, _ = self.law.unit(np.clip(np.asarray(t) / self.duration, 0.0, 1.0))
        return s, s1 / self.duration, s2 / self.duration**2


def joint_motion(path: JointPathOfS, law, duration: float, t) -> tuple[np.ndarray, ...]:
    """(s, q, q', q'', q''') at times t in [0, duration] of one segment."""
    (s, _, _), motion = _motion(path, law, duration, t)
    return (s, *motion)


_EVENLY_SPACED = np.linspace(0.0, 1.0, DENSE_POINTS)
_EVENLY_SPACED.setflags(write=False)


def dense_times(law, points: int | None = None) -> np.ndarray:
    """Normalised times of a law's dense check: ``points`` (default ``DENSE_POINTS``) evenly
    spaced plus both sides of its switch times, where a trapezoid's acceleration jumps
    (read-only: a law without switches, searched for its duration, asks for them at every
    step)."""
    switches = np.asarray(law.switch_times, dtype=float)
    if points is None or points == DENSE_POINTS:
        if switches.size == 0:
            return _EVENLY_SPACED
        points = DENSE_POINTS
    return np.unique(np.concatenate([np.linspace(0.0, 1.0, points),
                                     np.nextafter(switches, 0.0),
                                     np.nextafter(switches, 1.0)]))


STRETCH_POINTS = DENSE_POINTS
"""Times of a law at which ``law_stretch`` brackets the local maxima it refines."""


def unit_motion(path: JointPathOfS, law) -> PlanMotion:
    """A segment's motion with ``law`` stretched to 1 s, smooth between the law's switches."""
    return PlanMotion.of_piece(SegmentMotion(path, law, 1.0), 1.0,
                               np.asarray(law.switch_times, dtype=float))


def law_stretch(problem: PlanProblem, path: JointPathOfS, law, tip_path=None,
                floor: float | None = 0.0) -> float:
    """The shortest duration (s) of ``law``'s shape along ``path`` under the dynamic limits (0
    without them), exact: the least stretch of the law at 1 s under the rows at its points
    (``load_limits.law_stretch``), at ``STRETCH_POINTS`` times and both sides of its switches,
    every local maximum that could reach ``floor`` (s, the duration the caller compares it
    with) refined between them. ``Infeasible`` naming the cylinder, the point and the forces
    when gravity and soil alone break a limit."""
    if not load_limits(problem):
        return 0.0
    from planning.planners.load_limits import law_stretch as stretch
    return stretch(problem, path, law, full_coefficients(problem.machine, path),
                   dense_times(law, STRETCH_POINTS), tip_path, floor)


def law_peaks(problem: PlanProblem, path: JointPathOfS, law, floor=None, points=None,
              jerk: bool = False) -> Peaks:
    """The exact maxima of the 13 rod signals (``peaks.rod_signals``; 19 with ``jerk``, the rod
    jerk, for a law that gives its fourth derivative) of a segment stretched to 1 s: the exact
    peak search of its motion (``peaks.motion_peaks``), smooth between the law's switch times.
    ``floor`` (13,): also refine every local maximum that could reach it. ``points`` per piece
    of the law; by default enough for ``DENSE_POINTS`` over the segment and
    ``PATH_POINTS_PER_INTERVAL`` per smooth interval of the path."""
    switches = np.asarray(law.switch_times, dtype=float)
    if points is None:
        wanted = max(DENSE_POINTS, PATH_POINTS_PER_INTERVAL * path_intervals(path))
        points = max(MIN_POINTS_PER_PIECE, -(-wanted // (switches.size + 1)))
    return motion_peaks(problem.machine, unit_motion(path, law), points, floor,
                        jerk=jerk).signals


def unit_peaks(problem: PlanProblem, path: JointPathOfS, law,
               jerk: bool = False) -> CylinderPeaks:
    """Rod peaks of a segment stretched to 1 s, found exactly (``law_peaks``; with ``jerk`` the
    rod jerk too)."""
    return cylinder_peaks(law_peaks(problem, path, law, jerk=jerk).value)


def _peaks(segments: Sequence[Segment], durations) -> CylinderPeaks:
    return CylinderPeaks.worst([seg.peaks.scaled(d) for seg, d in zip(segments, durations)])


def plan_segments(problem: PlanProblem, method: str, segments: Sequence[Segment],
                  diagnostics: PlanDiagnostics | None = None) -> PlanResult:
    """Sample a chain of rest-to-rest segments at the problem's duration (or the shortest).

    With a load planned, each segment's shortest duration is also held to the dynamic limits
    (``law_stretch``: the exact least stretch of the law's shape)."""
    segments, load_reason, dense = _load_limited(problem, segments)
    shortest = sum(seg.shortest for seg in segments)
    duration = problem.duration if problem.duration is not None else shortest
    durations = [seg.shortest * duration / shortest for seg in segments]
    peaks = _peaks(segments, durations)
    ratio, reason = limit_ratio(peaks, problem.limits)
    if load_reason is not None and duration < shortest * (1.0 - 1e-12):
        from planning.planners.load_limits import segment_reason
        i = load_reason
        reason = segment_reason(problem, segments[i].path, segments[i].law, durations[i],
                                full_coefficients(problem.machine, segments[i].path),
                                dense_times(segments[i].law))
    if duration >= shortest and ratio > 1.0 + 1e-9:
        raise SolverFailed(f"{method} produced a plan over the limits ({reason}); please report it",
                           field="method", value=method)
    if duration < shortest * (1.0 - 1e-12):
        raise Infeasible(
            f"duration {duration:.4f} s is too short: {reason}; the shortest feasible duration "
            f"is {math.ceil(shortest * 1e4) / 1e4:.4f} s", field="duration", value=duration,
            limit=shortest)
    _check_stretched(problem, segments, durations, duration, shortest)
    starts = np.concatenate([[0.0], np.cumsum(durations)])
    starts[-1] = duration
    pieces = tuple(SegmentMotion(seg.path, seg.law, d) for seg, d in zip(segments, durations))
    motion = PlanMotion(starts, pieces, tuple(d * np.asarray(seg.law.switch_times, dtype=float)
                                              for seg, d in zip(segments, durations)))

    t = sample_times(problem, duration)
    # the samples and, with a load, the knot sides of the force peaks (``side_times``): one
    # evaluation of the motion and of the linkage for both
    sides = side_times(motion, t) if problem.load is not None else t[:0]
    states = motion.at(np.concatenate([t, sides]))
    joints = JointTrajectory(t, *(x[:t.size] for x in states), motion=motion)
    both = cylinder_derivatives(problem.machine, states.q)
    derivatives = tuple(d[:t.size] for d in both)   # once: cylinders, forces
    cylinders = CylinderTrajectory.from_joints(problem.machine, joints, derivatives)
    index = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(segments) - 1)
    path_error = 0.0
    wanted = np.full((t.size, 2), np.nan)      # the tip path's (x, y) where one is followed
    switch_times = []
    for i, (seg, piece) in enumerate(zip(segments, pieces)):
        mask = slice(None) if len(segments) == 1 else index == i     # one segment: every sample
        s, _, _ = piece.path_rates(t[mask] - starts[i])
        if seg.tip_path is not None and s.size:
            wanted[mask] = np.stack([np.broadcast_to(v, s.shape) for v in seg.tip_path.pose(s)],
                                    axis=-1)[:, :2]
        switch_times += list(starts[i] + durations[i]
                             * np.asarray(seg.law.switch_times, dtype=float))
    tip = tip_pose(problem.machine, joints.q)      # once: the path error and the result's tip
    followed = ~np.isnan(wanted[:, 0])
    if followed.any():
        path_error = float(np.max(np.hypot(*(tip[followed, :2] - wanted[followed]).T)))

    followed_path = any(seg.tip_path is not None for seg in segments)
    extra = dataclasses.replace(diagnostics or PlanDiagnostics(),
                                segment_durations=tuple(durations),
                                switch_times=tuple(switch_times),
                                max_path_error=path_error if followed_path else None)
    force_peaks = forces = side_motion = None
    if problem.load is not None:        # the exact required force at every sample
        forces = RodForceModel.of(problem.machine, problem.load).required(
            joints.q, joints.qd, joints.qdd, lever=derivatives[1])
        if sides.size:
            side_motion = rod_motion(problem.machine, problem.load,
                                     *(x[t.size:] for x in states[:3]),
                                     derivatives=tuple(d[t.size:] for d in both))
    # without planned dynamic limits the force peaks are the motion's only (assemble_result's)
    if problem.load is not None and load_limits(problem):   # on the law's dense grid too
        from planning.planners.load_limits import segment_force_peaks
        force_peaks = ForcePeaks.worst([
            segment_force_peaks(problem, seg.path, seg.law, d,
                                full_coefficients(problem.machine, seg.path),
                                dense_times(seg.law), points)
            for seg, d, points in zip(segments, durations, dense)])
    return assemble_result(method, problem, joints, shortest_duration=shortest,
                           peaks=peaks, diagnostics=extra, tip=tip, cylinders=cylinders,
                           force_peaks=force_peaks, forces=forces, sides=side_motion)


def _check_stretched(problem: PlanProblem, segments, durations, duration: float,
                     shortest: float) -> None:
    """``Infeasible`` where a segment stretched to a duration between its shortest and its
    ``load_safe`` breaks a dynamic limit (the exact check, ``load_limits.law_ratio``): a law
    at an outlet chamber's limit while it lowers a load does not always come back within it
    when slowed down (slower lowering raises the outlet's pressure)."""
    from planning.planners.load_limits import EXACT_MARGIN, law_ratio, segment_reason

    for seg, d in zip(segments, durations):
        if seg.load_safe is None or not seg.shortest * (1.0 + 1e-9) < d < seg.load_safe:
            continue
        coefficients = full_coefficients(problem.machine, seg.path)
        times = dense_times(seg.law)
        if law_ratio(problem, seg.path, seg.law, d, times) > 1.0 - EXACT_MARGIN:
            safe = sum(s.load_safe if s.load_safe is not None else s.shortest for s in segments)
            raise Infeasible(
                f"duration {duration:.4f} s: the plan stretched to it breaks a limit "
                f"({segment_reason(problem, seg.path, seg.law, d, coefficients, times)}); it "
                f"keeps every limit at its shortest, {math.ceil(shortest * 1e4) / 1e4:.4f} s"
                + (f", and from {math.ceil(safe * 1e4) / 1e4:.4f} s on"
                   if math.isfinite(safe) else ""), field="duration", value=duration,
                limit=safe if math.isfinite(safe) else shortest)


def _load_limited(problem: PlanProblem, segments: Sequence[Segment]):
    """(segments with their shortest durations held to the dynamic limits too, exactly
    (``law_stretch``), the index of the last segment whose shortest a dynamic limit sets, or
    None, and each segment's ``load_limits.dense_points`` for its force peaks (None each without
    dynamic limits))."""
    if not load_limits(problem):
        return segments, None, [None] * len(segments)
    from planning.planners.load_limits import EXACT_MARGIN, dense_points, exact_law_shortest
    out, reason, dense = [], None, []
    for i, seg in enumerate(segments):
        coefficients = full_coefficients(problem.machine, seg.path)
        dense.append(seg.dense_points if seg.dense_points is not None
                     else dense_points(problem, seg.path, seg.law, coefficients,
                                       dense_times(seg.law)))
        found = seg.load_stretch       # the planner's, from the same exact check
        if found is None:
            found = law_stretch(problem, seg.path, seg.law, seg.tip_path, seg.shortest)
        factor = found * (1.0 + MARGIN)
        safe = (seg.load_safe or math.inf) if seg.load_exact else None
        if (factor > seg.shortest * (1.0 + EXACT_WORTH) and not seg.moving
                and not seg.load_exact):
            # the rows' answer holds the limits; the limits themselves decide how much shorter
            safe = factor
            factor = exact_law_shortest(problem, seg.path, seg.law, dense_times(seg.law),
                                        seg.shortest, factor)
        elif factor > seg.shortest and not seg.moving and not seg.load_exact:
            # the rows' tangents at the law's own speeds are exact to round-off where they
            # bind (``load_limits.law_stretch``): a margin for it
            factor = found * (1.0 + EXACT_MARGIN)
        if factor > seg.shortest and seg.moving:
            # stretching would change its boundary rates: the planner broke a dynamic limit
            from planning.planners.load_limits import segment_reason
            raise SolverFailed(
                "a plan from a moving state is over a dynamic limit ("
                + segment_reason(problem, seg.path, seg.law, seg.shortest,
                                 coefficients, dense_times(seg.law)) + "); please report it",
                field="method")
        if factor > seg.shortest:
            seg = dataclasses.replace(seg, shortest=factor)
            reason = i
        if safe is not None and safe > seg.shortest:
            seg = dataclasses.replace(seg, load_safe=safe)
        out.append(seg)
    return out, reason, dense
