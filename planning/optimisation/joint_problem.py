"""Joint-space minimum jerk through waypoints as an NLP (the formulation; the solve loop is in
``driver.py``).

Discretisation: S = M - 1 segments between the M waypoints, each split into ``n`` equal intervals
of free length h_i = D_i / n, D_i the segment's duration (a decision variable; so the optimiser
shares time between segments). On every interval the snap u (3,) (the fourth derivative) is
constant and the state (q, qd, qdd, qddd) at the knots follows the exact fourfold-integrator step

    q+ = q + h qd + h^2/2 qdd + h^3/6 qddd + h^4/24 u,   qd+ = qd + h qdd + h^2/2 qddd + h^3/6 u,
    qdd+ = qdd + h qddd + h^2/2 u,                       qddd+ = qddd + h u,

so the plan is exactly a C3 piecewise quartic whose jerk is continuous and linear inside each
interval, with integral of jerk^2 = sum h (j^2 + j j+ + j+^2) / 3. Where no limit binds the
optimum's jerk is a quadratic in time: a continuous piecewise-linear jerk follows it to O(h^4)
in the jerk integral, a piecewise-constant one (the formulation before) only to O(h^2) (rest to
rest: 0.87 % above the exact quintic at 24 intervals, 0.0003 % with constant snap). Waypoint i is
the knot i n. Rod rows (``rod_rows.py``: speed, acceleration and flow) sit at every interior knot,
at the middle of every interval and at two more points beside the ends (``EDGE_POINTS``), whose (q,
qd, qdd) are decision variables tied to the quartic (as in the path problem): a constant jerk's rod
acceleration is nearly linear inside an interval and peaks at the knots, a continuous jerk's bulges
between them (with speed rows alone at the middles the free-time plan through THREE crossed the
acceleration limit and was slowed down 1.3 % at 12 intervals, 6.8 % at 8). Joint ranges are bounds
on every knot and rows at seven points inside every interval (the eighths; the exact quartic
there): with knots alone a plan through a waypoint 0.25 mrad inside a range overshot it between
them by up to 0.8 mrad, more than narrowing the other knots' ranges could repair, and at 12
intervals five points per interval still left it 0.02 mrad out.

Decision vector: knot states [q(3), qd(3), qdd(3), qddd(3)] for knots 0..N, then snaps u(3) for
intervals 0..N-1, then the inner states [q(3), qd(3), qdd(3)] (the middles of intervals 0..N-1,
then the ``EDGE_POINTS``), then the S segment durations. Parameters: [time
weight / scale, 1 / scale]; the objective is (integral of jerk^2 + time weight * T) / scale, scale
making it of order one at the initial guess. Everything else (waypoints, boundary state, limits,
duration) is a bound, so one built solver serves every problem with the same machine, S and n (and
whether the pump flow is limited, which adds flow rows).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from planning.errors import InvalidProblem
from planning.interpolation.quintic import QuinticSpline
from planning.kinematics.cylinders import cylinder_lengths
from planning.machine.model import Machine
from planning.optimisation.frozen_rows import FrozenJointRows, symbolic_joint_rows
from planning.optimisation.motion import JointMotion
from planning.optimisation.nlp import NlpSpec
from planning.optimisation.rod_rows import (
    RodLayout,
    RodPoint,
    flow_coefficients,
    rod_bounds,
)
from planning.optimisation.solver import Bounds
from planning.optimisation.stacks import cylinder_stack
from planning.optimisation.timelaw import PiecewiseQuartic
from planning.planners.problem import MAX_DURATION, MIN_DURATION, BoundaryState, RodLimits
from planning.planners.sampling import rod_peaks, shortest_by_scaling

STATE = 12
MIDDLE = 9
"""(q, qd, qdd) at the middle of each interval: decision variables tied to the quartic, so that
the middle gets full rod rows like a knot."""
GUESS_POINTS_PER_SEGMENT = 40
EDGE_POINTS = ((0, 0.75), (-1, 0.25))
"""(interval, fraction of its length) of the two inner points beside the ends, besides the
middles: there the state is fixed at the end knot, which has no rod rows, and a rod acceleration
held at the middle and the far knot alone can bulge between them by 12.5 % (a quadratic through
0, 1, 1 peaks at 1.125 at three quarters). F34's fastest plan crossed the bucket's acceleration
limit by 11.8 % there and was slowed down 5.8 % to clear it."""
RANGE_ROW_POINTS = tuple(np.arange(1, 8) / 8)
"""Where inside each interval (fraction of its length) the joint ranges are rows."""




def advance(q, v, a, j, u, dt) -> tuple:
    """(q, qd, qdd, qddd) a time ``dt`` after a knot in state (q, v, a, j) under snap ``u``: the
    exact quartic (numbers, arrays or CasADi expressions)."""
    return (q + dt * (v + dt * (a / 2 + dt * (j / 6 + dt * u / 24))),
            v + dt * (a + dt * (j / 2 + dt * u / 6)), a + dt * (j + dt * u / 2), j + dt * u)


def rest_to_rest_time(distance: np.ndarray, speed: np.ndarray, acceleration: np.ndarray):
    """Shortest time (s) to move ``distance`` (m) from rest to rest under a speed and an
    acceleration bound: 2 sqrt(d/a), or d/v + v/a once the speed bound is reached. Elementwise."""
    return np.where(distance <= speed**2 / acceleration, 2.0 * np.sqrt(distance / acceleration),
                    distance / speed + speed / acceleration)


def machine_flow_coefficients(machine: Machine) -> np.ndarray:
    """(8, 3) pump-flow row coefficients (m^2) from the machine's cylinder areas."""
    return flow_coefficients([c.piston_area for c in machine.cylinders],
                             [c.annulus_area for c in machine.cylinders])


def pump_limited(machine: Machine, limits: RodLimits) -> bool:
    """Whether ``limits`` bound the pump flow; they must use the machine's cylinder areas, which
    the flow rows are built with."""
    if limits.max_pump_flow is None:
        return False
    areas = np.array([[c.piston_area, c.annulus_area] for c in machine.cylinders])
    if not np.allclose(np.stack([limits.piston_area, limits.annulus_area], axis=1), areas,
                       rtol=1e-12, atol=0.0):
        raise InvalidProblem("limits.piston_area and annulus_area must be the machine's cylinder "
                             "areas (build the limits with RodLimits.of(machine))",
                             field="limits")
    return True


def _quintic_jerk_integral(spline: QuinticSpline) -> float:
    """Integral of the summed squared jerk of ``spline`` (rad^2/s^5): its jerk is a quadratic
    on each piece, integrated exactly by three-point Gauss-Legendre."""
    nodes, weights = np.polynomial.legendre.leggauss(3)
    knots = np.asarray(spline.knots, dtype=float)
    half = np.diff(knots)[:, None] / 2
    t = (knots[:-1, None] + half * (nodes + 1)).ravel()
    return float(np.sum((half * weights).ravel() * np.sum(spline(t, 3) ** 2, axis=1)))


class JointFormulation:
    """The NLP for one request: waypoints (M, 3) rad, boundary state, limits, ``n`` intervals per
    segment."""

    def __init__(self, machine: Machine, waypoints: np.ndarray, boundary: BoundaryState,
                 limits: RodLimits, intervals_per_segment: int, load=None) -> None:
        self.machine = machine
        self.waypoints = np.asarray(waypoints, dtype=float)
        self.boundary = boundary
        self.limits = limits
        self.flow = pump_limited(machine, limits)
        self.segments = self.waypoints.shape[0] - 1
        self.n = intervals_per_segment
        self.intervals = self.segments * self.n
        self._u0 = STATE * (self.intervals + 1)
        self.inner = ([(k, 0.5) for k in range(self.intervals)]
                      + [(k % self.intervals, fraction) for k, fraction in EDGE_POINTS])
        """(interval, fraction of its length) of the inner points whose (q, qd, qdd) are
        decision variables with rod rows: every middle, then the ``EDGE_POINTS``."""
        self.rod_points = self.intervals - 1 + len(self.inner)
        self._m0 = self._u0 + 3 * self.intervals
        self._d0 = self._m0 + MIDDLE * len(self.inner)
        self.size = self._d0 + self.segments
        self.frozen = (None if load is None
                       else FrozenJointRows.of(load, 2 * self.intervals - 1))
        """A planned load's dynamic limits (``frozen_rows``) at the interior knots and the
        interval middles: ``load`` is (q, qd, qdd) -> their rows (``planning.constraints``)."""

    @property
    def constraint_margin(self) -> float:
        """Relative margin of the rod rows: 99.9 % of each limit at 24 intervals per segment, 99.5 %
        at fewer. Where the motion crosses a limit between them (its rod acceleration bulges
        between knots, by about 4x less at 24 intervals than at 12), the rows around the crossing
        are tightened and the problem solved again (``driver``). The 0.5 % margin on every row at
        24 intervals cost 0.3-1.2 % of jerk at a given duration near the shortest (the README's
        joint move at 1.08 and 1.10 s) against a converged reference; at 12, 0.1 % let a moving
        start under a pump-flow limit cross it by 1.5 % between rows, past two tightenings."""
        return 1e-3 if self.n >= 24 else 5e-3

    check_points = 32
    """Dense re-check points per interval: the intervals are twice as long as the constant-jerk
    formulation's 24 per segment were, so as many points in time as its 16."""

    @property
    def key(self) -> tuple:
        """What the built solver depends on."""
        return ("joint", self.machine, self.segments, self.n, self.flow,
                self.frozen.count if self.frozen else 0)

    @property
    def rest_to_rest(self) -> bool:
        return self.boundary.at_rest

    # -- the symbolic problem (depends on ``key`` only) ----------------------------------------

    def spec(self) -> NlpSpec:
        x = ca.SX.sym("x", self.size)
        p = ca.SX.sym("p", 2 + (FrozenJointRows.parameter_count(2 * self.intervals - 1,
                                                                 self.frozen.count)
                                if self.frozen else 0))
        stack = cylinder_stack(self.machine)
        durations = x[self._d0:]
        g, jerk = [], 0
        for k in range(self.intervals):
            h = durations[k // self.n] / self.n
            state, u = self._interval(x, k)
            nxt = x[STATE * (k + 1):STATE * (k + 2)]
            g.append(nxt - ca.vertcat(*advance(*state, u, h)))
            j = state[3]
            jerk += h * ca.sumsqr(j) + h**2 * ca.dot(j, u) + h**3 / 3 * ca.sumsqr(u)
        for r, (k, fraction) in enumerate(self.inner):
            h = durations[k // self.n] / self.n
            state, u = self._interval(x, k)
            m = self._m0 + MIDDLE * r
            g.append(x[m:m + MIDDLE] - ca.vertcat(*advance(*state, u, fraction * h)[:3]))
        g.append(ca.sum1(durations))
        for k in range(self.intervals):     # the quartic inside each interval
            h = durations[k // self.n] / self.n
            state, u = self._interval(x, k)
            for tau in RANGE_ROW_POINTS:
                g.append(advance(*state, u, tau * h)[0])
        if self.frozen:
            g.append(symbolic_joint_rows(p[2:], self._load_points(x, lambda v: ca.vertcat(*v)),
                                         self.frozen.count))
        points = []
        for i in ([STATE * k for k in range(1, self.intervals)]
                  + [self._m0 + MIDDLE * e for e in range(len(self.inner))]):
            points.append(RodPoint(stack(x[i:i + 3]), (i, i + 1, i + 2), (i + 3, i + 4, i + 5),
                                   (i + 6, i + 7, i + 8)))
        layout = RodLayout(points, [],
                           machine_flow_coefficients(self.machine) if self.flow else None)
        return NlpSpec(x, p, p[1] * jerk + p[0] * ca.sum1(durations), ca.vertcat(*g), layout)

    # -- numbers for one solve -----------------------------------------------------------------

    def bounds(self, duration: float | None, margin: float, range_shrink: float) -> Bounds:
        """Bounds for a fixed ``duration`` (s) or free time (None); rod limits scaled by
        (1 - margin: one number, or one per rod row, ``rod_bounds``); joint ranges narrowed by
        ``range_shrink`` (rad) at non-waypoint knots."""
        low = self.machine.joint_limits[:, 0] + range_shrink
        high = self.machine.joint_limits[:, 1] - range_shrink
        lbx = np.full(self.size, -np.inf)
        ubx = np.full(self.size, np.inf)
        states_lb = lbx[:self._u0].reshape(-1, STATE)
        states_ub = ubx[:self._u0].reshape(-1, STATE)
        states_lb[:, :3], states_ub[:, :3] = low, high
        states_lb[::self.n, :3] = states_ub[::self.n, :3] = self.waypoints
        b = self.boundary
        states_lb[0, 3:9] = states_ub[0, 3:9] = np.concatenate([b.start_velocity,
                                                                b.start_acceleration])
        states_lb[-1, 3:9] = states_ub[-1, 3:9] = np.concatenate([b.end_velocity,
                                                                  b.end_acceleration])
        lbx[self._d0:], ubx[self._d0:] = MIN_DURATION, MAX_DURATION
        rod_lower, rod_upper = rod_bounds(self.limits, margin, self.rod_points, 0, self.flow)
        total = [duration, duration] if duration is not None else [-np.inf, np.inf]
        zeros = np.zeros(STATE * self.intervals + MIDDLE * len(self.inner))
        rows = self.intervals * len(RANGE_ROW_POINTS)
        load_upper = (self.frozen.upper(1.0 - float(np.min(margin))) if self.frozen
                      else np.zeros(0))
        return Bounds(lbx, ubx,
                      np.concatenate([zeros, total[:1], np.tile(low, rows),
                                      np.full(load_upper.size, -np.inf), rod_lower]),
                      np.concatenate([zeros, total[1:], np.tile(high, rows), load_upper,
                                      rod_upper]))

    def parameters(self, time_weight: float, scale: float) -> np.ndarray:
        return np.concatenate([[time_weight / scale, 1.0 / scale],
                               self.frozen.parameters() if self.frozen else []])

    def _interval(self, x, k) -> tuple[tuple, object]:
        """((q, qd, qdd, qddd) at knot k, the snap of interval k): slices of ``x``."""
        i = STATE * k
        return ((x[i:i + 3], x[i + 3:i + 6], x[i + 6:i + 9], x[i + 9:i + 12]),
                x[self._u0 + 3 * k:self._u0 + 3 * k + 3])

    def _load_points(self, x, join) -> list:
        """(q, qd, qdd) (9,) of the dynamic-limit points, the interior knots then the interval
        middles (the exact quartic), from the decision vector ``x``; ``join`` stacks three
        3-vectors (``ca.vertcat`` or ``np.concatenate``)."""
        return ([x[STATE * k:STATE * k + 9] for k in range(1, self.intervals)]
                + [x[self._m0 + MIDDLE * k:self._m0 + MIDDLE * (k + 1)]
                   for k in range(self.intervals)])

    def row_points(self, x: np.ndarray) -> tuple[np.ndarray, ...]:
        """(q, qd, qdd) (P, 3) each at the dynamic-limit points of ``x``."""
        z = np.stack(self._load_points(x, np.concatenate))
        return z[:, :3], z[:, 3:6], z[:, 6:]

    def _fractions(self) -> np.ndarray:
        """Segment shares of the duration, as the quintic planner shares them (rod travel/speed)."""
        travel = np.abs(np.diff(cylinder_lengths(self.machine, self.waypoints), axis=0))
        effort = np.max(travel / self.limits.max_speed, axis=1)
        return effort / effort.sum()

    def _quintic(self, fractions: np.ndarray, duration: float) -> QuinticSpline:
        knots = duration * np.concatenate([[0.0], np.cumsum(fractions)])
        knots[-1] = duration
        b = self.boundary
        return QuinticSpline(knots, self.waypoints, b.start_velocity, b.start_acceleration,
                             b.end_velocity, b.end_acceleration)

    def quintic_duration(self) -> float:
        """Rest-to-rest quintic's shortest duration (s) on a coarse grid: the free-time guess."""
        spline = self._quintic(self._fractions(), 1.0)
        t = np.linspace(0.0, 1.0, GUESS_POINTS_PER_SEGMENT * self.segments + 1)
        peaks = rod_peaks(self.machine, spline(t), spline(t, 1), spline(t, 2))
        return shortest_by_scaling(peaks, self.limits, 0.0)

    def guess(self, duration: float | None, time_weight: float = 0.0
              ) -> tuple[np.ndarray, float]:
        """Initial point (the quintic through the waypoints) and its duration (s): ``duration``,
        or with the duration free the longest of the quintic's own shortest, the duration at
        which it best trades its jerk against ``time_weight`` (rad^2/s^6) and ``MIN_DURATION``
        per segment."""
        fractions = self._fractions()
        if duration is None:
            duration = max(self.quintic_duration(), MIN_DURATION * self.segments)
            if self.rest_to_rest and time_weight > 0:
                # J(T) = J(1) / T^5 for the quintic through the waypoints stretched to T: the
                # least J(T) + w T is at T = (5 J(1) / w)^(1/6). For a tiny move that, not the
                # rod limits, sets the pace (a 1e-9 rad move: 0.84 ms, the quintic's shortest
                # 0.05 ms), and a guess far from it left Ipopt on a flat objective.
                jerk = _quintic_jerk_integral(self._quintic(fractions, 1.0))
                duration = max(duration, (5.0 * jerk / time_weight) ** (1 / 6))
        spline = self._quintic(fractions, duration)
        steps = np.repeat(duration * fractions / self.n, self.n)
        t = np.concatenate([[0.0], np.cumsum(steps)])
        t[-1] = duration
        jerk = spline(t, 3)
        snap = np.diff(jerk, axis=0) / steps[:, None]
        middle = self._inner_times(t)
        # the quintic may swing out of a joint range between waypoints, where the linkage (its
        # bucket four-bar) may not close: rows of NaN, and Ipopt stops at once; inside, it does
        low, high = self.machine.joint_limits[:, 0], self.machine.joint_limits[:, 1]
        x = np.concatenate([np.hstack([np.clip(spline(t), low, high), spline(t, 1),
                                       spline(t, 2), jerk]).ravel(),
                            snap.ravel(),
                            np.hstack([np.clip(spline(middle), low, high), spline(middle, 1),
                                       spline(middle, 2)]).ravel(), duration * fractions])
        return x, duration

    def duration_lower_bound(self) -> float:
        """A duration (s) no plan can beat: each segment moves every rod by its length change at
        most at the speed limit of its direction; at rest at both ends each rod covers its total
        travel at best with a speed and acceleration bang-bang."""
        limits = self.limits
        change = np.diff(cylinder_lengths(self.machine, self.waypoints), axis=0)
        travel = np.abs(change)
        speed = np.where(change > 0, limits.max_extend_speed, limits.max_retract_speed)
        bound = float(np.sum(np.max(travel / speed, axis=1)))
        if self.rest_to_rest:
            bound = max(bound, float(np.max(rest_to_rest_time(
                travel.sum(axis=0), limits.max_speed, limits.max_acceleration))))
        return bound

    # -- from a solution -------------------------------------------------------------------------

    def motion(self, x: np.ndarray) -> JointMotion:
        """The exact piecewise quartic of a decision vector (integrated from its initial
        state)."""
        states = x[:self._u0].reshape(-1, STATE)
        snap = x[self._u0:self._m0].reshape(-1, 3)
        # Ipopt relaxes its bounds by 1e-8: the segments last at least the library's shortest
        durations = np.clip(x[self._d0:], MIN_DURATION, MAX_DURATION)
        steps = np.repeat(durations / self.n, self.n)
        joints = PiecewiseQuartic.integrate(steps, states[0, :3], states[0, 3:6],
                                            states[0, 6:9], states[0, 9:], snap)
        # the waypoints and the end state exactly, not to Ipopt's tolerance
        b = self.boundary
        return JointMotion(joints.meeting(
            {k * self.n: self.waypoints[k] for k in range(1, self.segments + 1)},
            b.end_velocity, b.end_acceleration))

    def decision(self, motion: JointMotion) -> np.ndarray:
        """The decision vector of a motion with this structure (to warm-start from it)."""
        c = motion.joints
        states = np.hstack([c.position, c.velocity, c.acceleration, c.jerk])
        durations = c.steps.reshape(self.segments, self.n).sum(axis=1)
        middles = motion.sample(self._inner_times(c.knots))
        return np.concatenate([states.ravel(), c.snap.ravel(),
                               np.hstack([middles.q, middles.qd, middles.qdd]).ravel(),
                               durations])

    def _inner_times(self, knots: np.ndarray) -> np.ndarray:
        """(len(inner),) s: the inner points' times, from the knot times (N + 1,) s."""
        k, fraction = (np.array(column) for column in zip(*self.inner))
        return knots[k] + fraction * (knots[k + 1] - knots[k])

    def rod_point_times(self, motion: JointMotion) -> np.ndarray:
        """(``rod_points``,) s: where the rod rows are, in their order (interior knots, then
        the inner points)."""
        knots = motion.knots
        return np.concatenate([knots[1:-1], self._inner_times(knots)])

    def waypoint_times(self, motion: JointMotion) -> np.ndarray:
        """(M,) s: when the motion passes the waypoints."""
        return np.array(motion.knots[::self.n])

    def waypoint_error(self, motion: JointMotion) -> float:
        """Largest distance (rad, rad/s, rad/s^2 mixed) between the integrated motion and the
        waypoints and end state it must meet (the NLP meets them to its tolerance)."""
        c = motion.joints
        b = self.boundary
        return float(max(np.abs(c.position[::self.n] - self.waypoints).max(),
                         np.abs(c.velocity[-1] - b.end_velocity).max(),
                         np.abs(c.acceleration[-1] - b.end_acceleration).max()))
