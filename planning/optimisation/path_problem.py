"""Minimum jerk along a geometric path q(s), s in [0, 1], as an NLP (the formulation; the solve loop
is in ``driver.py``).

The decision is the time law s(t), rest to rest: N equal intervals of length h = T / N, constant
s'''' on each, the state (s, s', s'', s''') at the knots linked by the exact fourfold-integrator
step, so s(t) is a C3 piecewise quartic (``PiecewiseQuartic``) whose s''' is continuous: where no
limit binds, the joint jerk of the optimum is smooth and a continuous, piecewise-linear s''' follows
it far better than a piecewise-constant one (constant s''' on 32 intervals left the presets'
objective 0.5-0.6 % above a converged one). Joint jerk follows by the chain rule,

    q''' = q_s s''' + 3 q_ss s' s'' + q_sss s'^3,

and its squared norm is integrated by Simpson's rule on each interval (left end, middle, right end
of the exact quartic s(t)). The result's ``jerk_cost`` is recomputed on the exact motion by
Gauss-Legendre quadrature. The rod rows (``rod_rows.py``, at the interior knots and the middle of
every interval) use L_j(q_j(s)) as a function of s (``stacks.path_stacks``); s' >= 0 at the knots
keeps the motion moving forward along the path.

Decision vector: (s, s', s'', s''') for knots 0..N, s'''' for intervals 0..N-1, then T. Parameters:
[time weight / scale, 1 / scale, path parameters...]. The path's own joint ranges are checked
before solving (``check_path``): the time law cannot leave the path.
"""

from __future__ import annotations

import threading

import casadi as ca
import numpy as np

from planning.errors import InvalidProblem, Unreachable
from planning.machine.model import JOINTS, Machine
from planning.optimisation.joint_problem import (
    machine_flow_coefficients,
    pump_limited,
    rest_to_rest_time,
)
from planning.optimisation.checks import GAUSS
from planning.optimisation.frozen_rows import REPAIR_PER_INTERVAL, FrozenRows, symbolic_rows
from planning.optimisation.motion import PathMotion
from planning.optimisation.nlp import NlpSpec
from planning.optimisation.rod_rows import RodLayout, RodPoint, rod_bounds
from planning.optimisation.solver import Bounds
from planning.optimisation.stacks import compiled_path_stacks, path_stacks
from planning.optimisation.timelaw import PiecewiseQuartic
from planning.planners.problem import MAX_DURATION, MIN_DURATION, CylinderPeaks, RodLimits
from planning.planners.sampling import shortest_by_scaling

STATE = 4
MIDDLE = 3
"""(s, s', s'') at the middle of each interval: decision variables tied to the quartic, so
that the middle gets full rod rows (speed, acceleration, flow) like a knot."""
CHECK_POINTS = 2001
"""Points in s at which the path is checked (joint ranges, finite values) before solving."""
TRAVEL_POINTS = 501
"""Points in s on which the rods' travel is summed (for a lower bound on the duration)."""
EXACT_HESSIAN_INSTRUCTIONS = 200
"""A path whose fourth-derivative stack costs at most this many instructions (a joint-space
curve) gets the exact Hessian of the jerk integral: its fifth derivative is cheap, and Ipopt
needs fewer iterations than with Gauss-Newton (curved test path: 12 against 16). A Cartesian
path's stack (inverse kinematics, ~670) gets the Gauss-Newton one, and its stacks compiled
(``stacks.compiled_path_stacks``): the Gauss-Newton Hessian needs no derivative through them."""


def _quintic_profile(tau: np.ndarray) -> tuple[np.ndarray, ...]:
    """s, ds/dtau, ..., d3s/dtau3 of 10 tau^3 - 15 tau^4 + 6 tau^5 (rest-to-rest minimum jerk)."""
    return (tau**3 * (10 - 15 * tau + 6 * tau**2), 30 * tau**2 * (1 - tau) ** 2,
            60 * tau * (1 - tau) * (1 - 2 * tau), 60 * (1 - 6 * tau + 6 * tau**2))


class PathEvaluator:
    """s (M,) -> (q, q_s, q_ss, q_sss), each (M, 3): the path's stack evaluated numerically."""

    def __init__(self, stack: ca.Function, parameters: np.ndarray) -> None:
        self._stack = stack
        self._parameters = parameters
        self._lock = threading.Lock()

    def blocks(self, s) -> np.ndarray:
        """(K, M, 3) derivative blocks at ``s`` (M,): K = the stack's columns."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        with self._lock:
            out = np.array(self._stack(s[None, :], self._parameters))
        return out.reshape(3, s.size, -1).transpose(2, 1, 0)

    def __call__(self, s):
        return tuple(self.blocks(s))


class PathFormulation:
    """The NLP for one request: a CasADi path ``q_of_s`` (with ``parameters``), limits, N
    intervals."""

    def __init__(self, machine: Machine, q_of_s, parameters: np.ndarray, limits: RodLimits,
                 intervals: int, load=None, derivatives=None) -> None:
        self.machine = machine
        self.limits = limits
        self.flow = pump_limited(machine, limits)
        self.q_of_s = q_of_s
        self.path_parameters = np.asarray(parameters, dtype=float).ravel()
        self.intervals = intervals
        self._u0 = STATE * (intervals + 1)
        self._m0 = self._u0 + intervals
        self.size = self._m0 + MIDDLE * intervals + 1
        functions = self._stacks()
        self.path = (derivatives if derivatives is not None
                     else PathEvaluator(functions.path_stack, self.path_parameters))
        """s (M,) -> (q, q_s, q_ss, q_sss) (M, 3) each: the path's derivatives, numerically,
        for the motion, its checks and the guess (``derivatives`` when given: the same path
        evaluated by numpy, several times faster on many points than the CasADi stack)."""
        self._path_values = PathEvaluator(functions.path_values, self.path_parameters)
        self._rod_motion = PathEvaluator(functions.rod_motion, self.path_parameters)
        self._travel_cache: np.ndarray | None = None
        self.frozen = None if load is None else FrozenRows.of(load, 2 * intervals - 1)
        """A planned load's dynamic limits (``frozen_rows``) at the interior knots and the
        interval middles: ``load`` is s (M,) -> their rows (``planning.constraints``)."""

    constraint_margin = 1e-3
    """Relative margin of the rod rows: they hold 99.9 % of each limit. With full rows at the
    middle of every interval the plans rarely cross a limit between them; the margin of 0.5 % the
    joint problem keeps cost 1.2 % more jerk on a speed-limited levelling plan."""

    @property
    def key(self) -> tuple:
        """What the built solver depends on (the path function object itself, not its values)."""
        return ("path", self.machine, self.q_of_s, self.path_parameters.size, self.intervals,
                self.flow, self.frozen.count if self.frozen else 0)

    rest_to_rest = True

    # -- before solving --------------------------------------------------------------------------

    def check_path(self) -> None:
        """``Unreachable`` if the path leaves a joint range, ``InvalidProblem`` if it is not finite
        or does not move."""
        s = np.linspace(0.0, 1.0, CHECK_POINTS)
        q = self._path_values(s)[0]
        if not np.all(np.isfinite(q)):
            i = int(np.argmax(~np.all(np.isfinite(q), axis=1)))
            raise InvalidProblem(f"the path is not finite at s = {s[i]:.4f}", field="path",
                                 value=float(s[i]))
        low, high = self.machine.joint_limits[:, 0], self.machine.joint_limits[:, 1]
        bad = (q < low - 1e-12) | (q > high + 1e-12)
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise Unreachable(
                f"the path leaves the {JOINTS[j]} joint range [{low[j]:.6f}, {high[j]:.6f}] rad "
                f"at s = {s[i]:.4f} ({q[i, j]:.6f} rad)", field="path", value=float(q[i, j]),
                limit=[float(low[j]), float(high[j])])
        if np.abs(q - q[0]).max() <= 1e-12:
            raise InvalidProblem("the path does not move any joint", field="path")

    def _travel(self) -> np.ndarray:
        """(3,) m: total variation of each cylinder length along the path, on ``TRAVEL_POINTS``
        points (so at most the true one)."""
        if self._travel_cache is None:
            lengths = self._rod_motion(np.linspace(0.0, 1.0, TRAVEL_POINTS))[0]
            self._travel_cache = np.abs(np.diff(lengths, axis=0)).sum(axis=0)
        return self._travel_cache

    # -- the symbolic problem (depends on ``key`` only) ----------------------------------------

    @property
    def exact_hessian(self) -> bool:
        """Whether the jerk integral's Hessian is exact (a cheap path), not Gauss-Newton."""
        stacks = path_stacks(self.machine, self.q_of_s, self.path_parameters.size)
        return stacks.jerk_stack.n_instructions() <= EXACT_HESSIAN_INSTRUCTIONS

    def _stacks(self):
        """The path's stacks: as built for an exact Hessian (differentiated again), else
        compiled."""
        build = path_stacks if self.exact_hessian else compiled_path_stacks
        return build(self.machine, self.q_of_s, self.path_parameters.size)

    def spec(self) -> NlpSpec:
        steps = self.intervals
        functions = self._stacks()
        jerk_stack, rod_stack = functions.jerk_stack, functions.rod_stack
        x = ca.SX.sym("x", self.size)
        load_parameters = (FrozenRows.parameter_count(2 * steps - 1, self.frozen.count)
                           if self.frozen else 0)
        p = ca.SX.sym("p", 2 + self.path_parameters.size + load_parameters)
        path_p = p[2:2 + self.path_parameters.size]
        duration = x[-1]
        h = duration / steps

        def state(k):
            i = STATE * k
            return x[i], x[i + 1], x[i + 2]

        def jerk(k):
            return x[STATE * k + 3]

        def jerk_rows(stack, z, u, factor):
            """Residual rows factor * w * q''' at a point whose (s, s', s'') are the expressions
            ``z`` of x, and their Jacobian by the chain rule: q''' = q_s u + 3 q_ss s' s'' +
            q_sss s'^3 and its partials (with q_ssss), times d(z, u, T)/dx (polynomial, cheap)."""
            s, sd, sdd = z
            q1, q2, q3, q4 = stack[:, 1], stack[:, 2], stack[:, 3], stack[:, 4]
            scaled = factor * weight
            value = scaled * (q1 * u + 3 * q2 * sd * sdd + q3 * sd**3)
            outer = ca.horzcat(scaled * (q2 * u + 3 * q3 * sd * sdd + q4 * sd**3),
                               scaled * 3 * (q2 * sdd + q3 * sd**2), scaled * 3 * q2 * sd,
                               scaled * q1, value / (2 * duration))     # d weight/dT = w / 2T
            inner = ca.jacobian(ca.vertcat(s, sd, sdd, u, duration), x)
            return value, ca.mtimes(outer, inner)

        stacks = [jerk_stack(state(k)[0], path_p) for k in range(steps + 1)]
        g, residuals, jacobians = [], [], []
        weight = ca.sqrt(h / 6)      # Simpson's rule: h/6 (left^2 + 4 middle^2 + right^2)
        def advance(s, sd, sdd, sddd, u, dt):
            """(s, s', s'', s''') a time dt after a knot: the exact quartic."""
            return (s + dt * (sd + dt * (sdd / 2 + dt * (sddd / 6 + dt * u / 24))),
                    sd + dt * (sdd + dt * (sddd / 2 + dt * u / 6)),
                    sdd + dt * (sddd + dt * u / 2), sddd + dt * u)

        points = []
        for k in range(steps):
            u = x[self._u0 + k]
            step = advance(*state(k), jerk(k), u, h)
            g.append(ca.vertcat(*state(k + 1), jerk(k + 1)) - ca.vertcat(*step))
            m = self._m0 + MIDDLE * k
            middle = advance(*state(k), jerk(k), u, h / 2)
            g.append(x[m:m + MIDDLE] - ca.vertcat(*middle[:3]))
            middle_state = (x[m], x[m + 1], x[m + 2])
            for value, jacobian in (jerk_rows(stacks[k], state(k), jerk(k), 1.0),
                                    jerk_rows(jerk_stack(x[m], path_p), middle_state, middle[3],
                                              2.0),
                                    jerk_rows(stacks[k + 1], state(k + 1), jerk(k + 1), 1.0)):
                residuals.append(value)
                jacobians.append(jacobian)
            points.append(RodPoint(rod_stack(x[m], path_p), (m,) * 3, (m + 1,) * 3, (m + 2,) * 3))
        for k in range(1, steps):
            i = STATE * k
            points.append(RodPoint(rod_stack(x[i], path_p), (i,) * 3, (i + 1,) * 3, (i + 2,) * 3))
        layout = RodLayout(points, [], machine_flow_coefficients(self.machine) if self.flow
                           else None)
        if self.frozen:
            g.append(symbolic_rows(p[2 + self.path_parameters.size:],
                                   self._load_points(lambda i: x[i]), self.frozen.count))
        residuals = ca.vertcat(*residuals)
        if self.exact_hessian:
            return NlpSpec(x, p, p[1] * ca.sumsqr(residuals) + p[0] * duration, ca.vertcat(*g),
                           layout)
        return NlpSpec(x, p, p[1] * ca.sumsqr(residuals) + p[0] * duration, ca.vertcat(*g),
                       layout, residuals=residuals, residual_weight=p[1],
                       residual_jacobian=ca.vertcat(*jacobians), linear_objective=p[0] * duration)

    # -- numbers for one solve -----------------------------------------------------------------

    def bounds(self, duration: float | None, margin: float, range_shrink: float) -> Bounds:
        """Bounds for a fixed ``duration`` (s) or free time (None); rod limits scaled by
        (1 - margin: one number, or one per rod row, ``rod_bounds``). ``range_shrink`` is unused:
        the path's joint ranges are checked up front."""
        lbx = np.full(self.size, -np.inf)
        ubx = np.full(self.size, np.inf)
        states_lb = lbx[:self._u0].reshape(-1, STATE)
        states_ub = ubx[:self._u0].reshape(-1, STATE)
        states_lb[:, 0], states_ub[:, 0] = 0.0, 1.0
        states_lb[:, 1] = 0.0
        states_lb[0, :3] = states_ub[0, :3] = (0.0, 0.0, 0.0)
        states_lb[-1, :3] = states_ub[-1, :3] = (1.0, 0.0, 0.0)
        if duration is None:
            lbx[-1], ubx[-1] = MIN_DURATION, MAX_DURATION
        else:
            lbx[-1] = ubx[-1] = duration
        rod_lower, rod_upper = rod_bounds(self.limits, margin, 2 * self.intervals - 1, 0,
                                          self.flow)
        zeros = np.zeros((STATE + MIDDLE) * self.intervals)
        load_upper = (self.frozen.upper(1.0 - float(np.min(margin))) if self.frozen
                      else np.zeros(0))
        return Bounds(lbx, ubx, np.concatenate([zeros, np.full(load_upper.size, -np.inf),
                                                rod_lower]),
                      np.concatenate([zeros, load_upper, rod_upper]))

    def parameters(self, time_weight: float, scale: float) -> np.ndarray:
        return np.concatenate([[time_weight / scale, 1.0 / scale], self.path_parameters,
                               self.frozen.parameters() if self.frozen else []])

    def _load_points(self, value) -> list:
        """(s, s', s'') of the dynamic-limit points, the interior knots then the interval
        middles, from ``value(i)``: entry i of the decision vector."""
        knots = [STATE * k for k in range(1, self.intervals)]
        middles = [self._m0 + MIDDLE * k for k in range(self.intervals)]
        return [(value(i), value(i + 1), value(i + 2)) for i in knots + middles]

    def row_points(self, x: np.ndarray) -> tuple[np.ndarray, ...]:
        """(s, u, x) = (s, s'', s'^2) (P,) each at the dynamic-limit points of ``x``."""
        s, sd, sdd = (np.array(column) for column in zip(*self._load_points(lambda i: x[i])))
        return s, sdd, sd * sd

    def dense_row_points(self, x: np.ndarray) -> tuple[np.ndarray, ...]:
        """(s, u, x) = (s, s'', s'^2) (M,) each of the time law of ``x`` on a dense grid, where
        the frozen rows are checked between their points (``FrozenRows.repair``)."""
        law = self.motion(x).time_law
        s, sd, sdd = (c[:, 0] for c in law.evaluate(law.dense_times(REPAIR_PER_INTERVAL))[:3])
        return s, sdd, sd * sd

    def quintic_duration(self) -> float:
        """Shortest duration (s) of the quintic time law on a grid: the free-time guess."""
        tau = np.linspace(0.0, 1.0, 401)
        s, s1, s2, _s3 = _quintic_profile(tau)
        _lengths, first, second = self._rod_motion.blocks(s)
        velocity = first * s1[:, None]
        acceleration = second * s1[:, None] ** 2 + first * s2[:, None]
        extend, retract = np.maximum(velocity, 0.0), np.maximum(-velocity, 0.0)
        flow = extend @ self.limits.piston_area + retract @ self.limits.annulus_area
        peaks = CylinderPeaks(np.abs(velocity).max(axis=0), np.abs(acceleration).max(axis=0),
                              extend.max(axis=0), retract.max(axis=0), float(flow.max()))
        return max(shortest_by_scaling(peaks, self.limits, 0.0), MIN_DURATION)

    def guess(self, duration: float | None, time_weight: float = 0.0
              ) -> tuple[np.ndarray, float]:
        """Initial point (the quintic time law) and its duration (s): ``duration``, or with the
        duration free the longer of the quintic law's own shortest and the duration at which it
        best trades its jerk against ``time_weight`` (rad^2/s^6; see ``JointFormulation``)."""
        if duration is None:
            duration = self.quintic_duration()
            if time_weight > 0:
                duration = max(duration, (5.0 * self._quintic_jerk() / time_weight) ** (1 / 6))
        n = self.intervals
        tau = np.arange(n + 1) / n
        s, s1, s2, s3 = _quintic_profile(tau)
        states = np.stack([s, s1 / duration, s2 / duration**2, s3 / duration**3], axis=1)
        snap = np.diff(s3) * n / duration**4          # the quintic's s'''' is linear: exact
        law = PiecewiseQuartic.integrate(np.full(n, duration / n), [0.0], [0.0], [0.0],
                                         states[0, 3:], snap[:, None])
        return np.concatenate([states.ravel(), snap, self._middles(law), [duration]]), duration

    def _quintic_jerk(self) -> float:
        """Integral of the summed squared joint jerk (rad^2/s^5) of the path followed by the
        quintic time law in 1 s (Gauss-Legendre, 6 points on each of 24 pieces)."""
        nodes, weights = GAUSS
        edges = np.linspace(0.0, 1.0, 25)
        half = np.diff(edges)[:, None] / 2
        tau = (edges[:-1, None] + half * (nodes + 1)).ravel()
        s, s1, s2, s3 = (a[:, None] for a in _quintic_profile(tau))
        _q, q_s, q_ss, q_sss = self.path(s[:, 0])
        jerk = q_s * s3 + 3.0 * q_ss * s1 * s2 + q_sss * s1**3
        return float(np.sum((half * weights).ravel() * np.sum(jerk**2, axis=1)))

    @staticmethod
    def _middles(law: PiecewiseQuartic) -> np.ndarray:
        """(s, s', s'') at the middle of every interval, flattened as in the decision vector."""
        middle = law.knots[:-1] + law.steps / 2
        return np.hstack([column for column in law.evaluate(middle)[:3]]).ravel()

    def duration_lower_bound(self) -> float:
        """A duration (s) no time law can beat: each rod covers its travel along the path from rest
        to rest, at best with a speed and acceleration bang-bang."""
        travel = self._travel()
        return float(np.max(rest_to_rest_time(travel, self.limits.max_speed,
                                              self.limits.max_acceleration)))

    # -- from a solution -------------------------------------------------------------------------

    def motion(self, x: np.ndarray) -> PathMotion:
        """The exact motion of a decision vector: the time law integrated from rest at s = 0."""
        duration = min(max(x[-1], MIN_DURATION), MAX_DURATION)   # Ipopt relaxes bounds by 1e-8
        steps = np.full(self.intervals, duration / self.intervals)
        law = PiecewiseQuartic.integrate(steps, [0.0], [0.0], [0.0], [x[3]],
                                         x[self._u0:self._u0 + self.intervals, None])
        # at rest at s = 1 exactly, not to Ipopt's tolerance
        return PathMotion(law.meeting({self.intervals: [1.0]}, [0.0], [0.0]), self.path)

    def decision(self, motion: PathMotion) -> np.ndarray:
        """The decision vector of a motion with this structure (to warm-start from it)."""
        law = motion.time_law
        states = np.hstack([law.position, law.velocity, law.acceleration, law.jerk])
        return np.concatenate([states.ravel(), law.snap[:, 0], self._middles(law),
                               [law.duration]])

    @staticmethod
    def rod_point_times(motion: PathMotion) -> np.ndarray:
        """(2 N - 1,) s: where the rod rows are, in their order (interval middles, then interior
        knots)."""
        knots = motion.knots
        return np.concatenate([(knots[:-1] + knots[1:]) / 2, knots[1:-1]])

    @staticmethod
    def waypoint_times(motion: PathMotion) -> np.ndarray:
        return np.array([0.0, motion.duration])

    @staticmethod
    def waypoint_error(motion: PathMotion) -> float:
        """Miss of the end state s = 1, s' = 0, s'' = 0 by the integrated time law."""
        law = motion.time_law
        return float(max(abs(law.position[-1, 0] - 1.0), abs(law.velocity[-1, 0]),
                         abs(law.acceleration[-1, 0])))
