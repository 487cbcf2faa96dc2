"""LSPB is the shortest trapezoid: against a brute-force search over the trapezoid's shape (how
long it accelerates and how long it brakes) and its duration that checks every limit in the time
domain, written here without the planner's code.

The oracle's rod coefficients come from independent vector geometry (``tests.oracles``): the
joint angles of the path by the oracle's own inverse kinematics (a straight joint line: by
interpolation), rod lengths L(s) on a fine grid of the path parameter, differentiated by central
differences, so rod velocity = L_s s' and rod acceleration = L_ss s'^2 + L_s s''. A trapezoid
(accelerate at a1 to the cruise rate v, cruise, brake at a2 to rest; a triangle without the
cruise) is sampled in time and kept only if every rod speed by direction, rod acceleration and
the pump flow hold at every sample.
"""

import dataclasses

import numpy as np
import pytest

from planning.errors import InvalidProblem, PlanningError
from planning.kinematics.tip import tip_pose
from planning.paths.tip_paths import LinePath, ParabolaPath, SplinePath
from planning.planners import plan
from planning.planners.boundary import START_HOLD
from planning.planners.problem import (BoundaryState, CartesianPath, JointPath, PlanProblem,
                                       RodLimits)
from planning.planners.sampling import limit_ratio, rod_peaks
from tests import oracles
from tests.plan_checks import assert_valid_plan
from tests.planning.test_paths import DIGGING, LEVELLING

ORACLE_POINTS = 20_001
TIME_POINTS = 2_000


def _oracle_lengths(machine, problem):
    """s (M,) -> (M, 3) cylinder lengths (m) along the problem's (first) segment, by the
    oracle's geometry."""
    if isinstance(problem.path, JointPath):
        start, end = (np.asarray(q, dtype=float) for q in problem.path.waypoints[:2])
        return lambda s: oracles.cylinder_lengths(machine, start + np.asarray(s)[:, None]
                                                  * (end - start))
    tip_path = problem.path.segments[0]     # its pose extends past s = 0 and 1, as differences need
    return lambda s: oracles.cylinder_lengths(machine, oracles.tip_inverse(machine,
                                                                           *tip_path.pose(s)))


class BruteForce:
    """The shortest trapezoid along a path, s in [0, 1], by grid search over its shape and
    bisection on its duration, every limit checked at time samples."""

    def __init__(self, machine, problem):
        s = np.linspace(0.0, 1.0, ORACLE_POINTS)
        self.s = s
        self.first, self.second = oracles.rod_coefficients_by_differences(
            _oracle_lengths(machine, problem), s, step=1e-5)
        self.limits = problem.limits

    def rod_motion(self, s, sd, sdd):
        """(rod velocity, rod acceleration) (R, P, 3) of the motions s(t), s'(t), s''(t) ((R, P)
        each), the coefficients linear between the oracle's grid points."""
        position = np.clip(s, 0.0, 1.0) * (self.s.size - 1)
        i = np.minimum(position.astype(int), self.s.size - 2)
        w = (position - i)[..., None]
        c1 = self.first[i] * (1 - w) + self.first[i + 1] * w           # (R, P, 3)
        c2 = self.second[i] * (1 - w) + self.second[i + 1] * w
        sd, sdd = sd[..., None], sdd[..., None]
        return c1 * sd, c2 * sd**2 + c1 * sdd

    def ratios(self, s, sd, sdd):
        """(speed, acceleration) (R,): the largest value over limit at every sample of each
        motion: rod speeds by direction and the pump flow, rod accelerations."""
        rod_velocity, rod_acceleration = self.rod_motion(s, sd, sdd)
        limits = self.limits
        speed = np.max(np.maximum(rod_velocity / limits.max_extend_speed,
                                  -rod_velocity / limits.max_retract_speed), axis=(1, 2))
        if limits.max_pump_flow is not None:
            flow = (np.maximum(rod_velocity, 0.0) @ limits.piston_area
                    + np.maximum(-rod_velocity, 0.0) @ limits.annulus_area)
            speed = np.maximum(speed, np.max(flow, axis=1) / limits.max_pump_flow)
        return speed, np.max(np.abs(rod_acceleration) / limits.max_acceleration, axis=(1, 2))

    def holds(self, s, sd, sdd):
        """(R,) True where the motions hold every limit at every sample."""
        speed, acceleration = self.ratios(s, sd, sdd)
        return (speed <= 1.0) & (acceleration <= 1.0)

    def shortest_for_shapes(self, rise, fall, points=TIME_POINTS):
        """(R,) the shortest duration (s) of the trapezoids accelerating for the fraction
        ``rise`` of their duration and braking for ``fall`` ((R,) each; rise + fall <= 1), from
        their samples lasting 1 s (``points`` times and both sides of the switches): stretched to
        T, s' scales as 1/T and s'' as 1/T^2, so rod speeds and the pump flow by 1/T, rod
        accelerations by 1/T^2."""
        v = 1.0 / (1.0 - 0.5 * (rise + fall))[:, None]       # the area under s' is 1
        t1, t2 = rise[:, None], 1.0 - fall[:, None]
        a1, a2 = v / t1, v / (1.0 - t2)
        u = np.linspace(0.0, 1.0, points)[None, :] + 0 * t1
        eps = 1e-12
        t = np.clip(np.concatenate([u, t1 * (1 - eps), t1 * (1 + eps), t2 * (1 - eps),
                                    t2 * (1 + eps)], axis=1), 0.0, 1.0)
        rising, falling = t < t1, t > t2
        s = np.where(rising, 0.5 * a1 * t**2,
                     np.where(falling, 1.0 - 0.5 * a2 * (1.0 - t) ** 2,
                              0.5 * v * t1 + v * (t - t1)))
        sd = np.where(rising, a1 * t, np.where(falling, a2 * (1.0 - t), v))
        sdd = np.where(rising, a1, np.where(falling, -a2, 0.0))
        speed, acceleration = self.ratios(s, sd, sdd)
        return np.maximum(speed, np.sqrt(acceleration))

    def shortest(self):
        """Shortest feasible duration (s) over the shapes: a grid of the triangle rise, fall >
        0, rise + fall <= 1, then grids zoomed around the best few, each a third as wide."""
        grid = np.linspace(0.025, 1.0, 40)
        rise, fall = (z.ravel() for z in np.meshgrid(grid, grid))
        keep = rise + fall <= 1.0 + 1e-12
        rise, fall = rise[keep], np.minimum(fall[keep], 1.0 - rise[keep])
        durations = self.shortest_for_shapes(rise, fall, TIME_POINTS // 2)
        step = grid[1] - grid[0]
        for zoom in range(ZOOMS):
            best = np.argsort(durations)[:ZOOM_CANDIDATES]
            offsets = np.linspace(-step, step, 7)
            d_rise, d_fall = (z.ravel() for z in np.meshgrid(offsets, offsets))
            rise = np.clip(np.concatenate([rise[b] + d_rise for b in best]), 1e-5, 1 - 1e-5)
            fall = np.clip(np.concatenate([fall[b] + d_fall for b in best]), 1e-5, 1.0 - rise)
            durations = self.shortest_for_shapes(
                rise, fall, TIME_POINTS if zoom >= ZOOMS - 2 else TIME_POINTS // 2)
            step /= 3
        return float(durations.min())


ZOOMS = 9
ZOOM_CANDIDATES = 3


def _dense_limit_ratio(problem, result, dense_factor=20):
    """Largest rod peak / limit (speeds by direction, accelerations, pump flow) of the plan
    re-sampled ``dense_factor`` times more densely."""
    dense = plan(dataclasses.replace(problem, duration=result.duration,
                                     sample_time=problem.sample_time / dense_factor,
                                     max_samples=10**7), "lspb")
    return limit_ratio(rod_peaks(problem.machine, dense.joints.q, dense.joints.qd,
                                 dense.joints.qdd), problem.limits)[0]


def _cartesian(machine, tip_path, **limits):
    return PlanProblem(machine, CartesianPath((tip_path,)), RodLimits.of(machine, **limits))


def _spline_through(machine, seed):
    rng = np.random.default_rng(seed)
    low, high = machine.joint_limits[:, 0], machine.joint_limits[:, 1]
    return SplinePath(tip_pose(machine, rng.uniform(low, high, size=(5, 3))),
                      machine.segment_lengths[2])


CASES = {
    "levelling": lambda m: _cartesian(m, LEVELLING),
    "digging": lambda m: _cartesian(m, DIGGING),
    "digging, direction limits and pump flow": lambda m: _cartesian(
        m, DIGGING, max_extend_speed=[0.3, 0.35, None], max_retract_speed=[None, 0.25, 0.3],
        max_pump_flow=1.2e-3),
    "levelling, tight accelerations": lambda m: _cartesian(
        m, LEVELLING, max_acceleration=[0.4, 0.6, 0.5]),
    "joint line": lambda m: PlanProblem(m, JointPath(np.array([[0.0, -1.5708, -1.0472],
                                                               [0.3491, -1.0472, -0.3491]])),
                                        RodLimits.of(m)),
    # the session's attack found asymmetric trapezoids 3-11 % shorter than LSPB's on these
    "shallow cut": lambda m: _cartesian(m, ParabolaPath((3.8, -1.1), (1.8, -1.1), 0.3,
                                                        (-1.9199, -3.1416))),
    "rising line": lambda m: _cartesian(m, LinePath((2.0, -2.0), (3.8, 0.0), (-1.8, -1.8))),
}


@pytest.mark.parametrize("case", list(CASES))
def test_lspb_is_the_shortest_trapezoid_within_a_tenth_of_a_percent(machine, case):
    """Within 0.1 % of (or below) the brute force over every trapezoid, symmetric or not, and
    nothing over a limit (``assert_valid_plan``: the motion returned, 20 times denser than its
    samples, with independent geometry)."""
    problem = CASES[case](machine)
    result = plan(problem, "lspb")
    assert_valid_plan(problem, result, "lspb")
    reference = BruteForce(machine, problem).shortest()
    assert result.duration <= reference * (1 + 1e-3), (result.duration, reference)


def test_the_five_waypoint_splines_that_failed_now_plan(machine):
    # found by random search over joint waypoints: quintic and toppra planned them, LSPB
    # answered "produced a plan over the limits ... please report it"
    waypoints = [[4.130311457997962, -1.2380676805510755, -0.6302055955275687],
                 [2.157780409762627, -0.7774377490232524, -3.780051649099132],
                 [1.061656833901958, -0.8697737154381303, -4.661803715782192],
                 [2.4106000258598064, -2.532066987029401, -2.836740573090303],
                 [2.2723690877752687, -0.6101211748574078, -3.313672357242815]]
    problem = _cartesian(machine, SplinePath(np.array(waypoints), machine.segment_lengths[2]))
    for method in ("quintic", "toppra"):
        plan(problem, method)
    result = plan(problem, "lspb")
    assert_valid_plan(problem, result, "lspb")
    reference = BruteForce(machine, problem).shortest()
    assert result.duration <= reference * (1 + 1e-3), (result.duration, reference)


def test_random_five_waypoint_splines_plan_whenever_the_quintic_does(machine):
    planned = 0
    for seed in range(40):
        problem = _cartesian(machine, _spline_through(machine, seed))
        try:
            plan(problem, "quintic")
        except PlanningError:
            continue
        assert _dense_limit_ratio(problem, plan(problem, "lspb"), dense_factor=4) <= 1 + 1e-9
        planned += 1
    assert planned >= 5


@pytest.mark.parametrize("field", ["start_velocity", "start_acceleration", "end_velocity",
                                   "end_acceleration"])
@pytest.mark.parametrize("case", ["joint line", "digging"])
def test_boundary_rates_are_refused_not_ignored(machine, field, case):
    problem = CASES[case](machine)
    boundary = BoundaryState(**{field: np.array([0.0, 0.05, 0.0])})
    with pytest.raises(InvalidProblem) as error:
        plan(PlanProblem(machine, problem.path, problem.limits, boundary=boundary), "lspb")
    if field.startswith("start_"):     # a moving start is planned when it lies along the path
        assert error.value.field == field and "does not lie along the path" in str(error.value)
    else:
        assert error.value.field == f"{field}.stick" and error.value.value == 0.05


class MovingBruteForce(BruteForce):
    """The shortest trapezoid from path rate ``v0`` with its first phase at s'' = ``a1``, by a
    search over the cruise rate v and the brake acceleration a2, every limit checked at time
    samples of the three phases (s'' = a1 until s' = v, cruise, s'' = -a2 to rest at s = 1)."""

    def __init__(self, machine, problem, v0, a1):
        super().__init__(machine, problem)
        self.v0, self.a1 = v0, a1

    def law_feasible(self, v, a2, points=TIME_POINTS):
        v0, a1 = self.v0, self.a1
        t1 = np.zeros_like(v) if a1 == 0 else (v - v0) / a1
        x1 = v0 * t1 + 0.5 * a1 * t1**2
        x2 = v**2 / (2 * a2)
        tc = (1.0 - x1 - x2) / v
        duration = t1 + tc + v / a2
        u = np.linspace(0.0, 1.0, points)
        eps = 1e-12
        edges = np.stack([t1 * (1 - eps), t1 * (1 + eps), (t1 + tc) * (1 - eps),
                          (t1 + tc) * (1 + eps)], axis=1)
        t = np.clip(np.concatenate([u[None] * duration[:, None], edges], axis=1), 0,
                    duration[:, None])
        v_, a2_, t1_, tc_, T, x1_ = (z[:, None] for z in (v, a2, t1, tc, duration, x1))
        first, brake = t < t1_, t > t1_ + tc_
        s = np.where(first, v0 * t + 0.5 * a1 * t**2,
                     np.where(brake, 1.0 - 0.5 * a2_ * (T - t)**2, x1_ + v_ * (t - t1_)))
        sd = np.where(first, v0 + a1 * t, np.where(brake, a2_ * (T - t), v_))
        sdd = np.where(first, a1, np.where(brake, -a2_, 0.0))
        return (tc >= 0) & (v > 0) & self.holds(s, sd, sdd), duration

    def shortest_for_rates(self, v):
        """(R,) shortest feasible duration over the brake acceleration for each cruise rate:
        the largest a2 found by bisection (a harder brake is shorter) from the softest, which
        brakes from the end of the first phase."""
        t1 = np.zeros_like(v) if self.a1 == 0 else (v - self.v0) / self.a1
        x1 = self.v0 * t1 + 0.5 * self.a1 * t1**2
        inside = x1 < 1.0 - 1e-9              # the first phase ends before the path does
        low = np.where(inside, v**2 / (2 * np.maximum(1.0 - x1, 1e-9)) * (1 + 1e-12), 1.0)
        high = np.full(v.size, 1e4)
        ok_low = self.law_feasible(v, low)[0] & inside
        while np.max(high / low) > 1 + 1e-9:
            middle = np.sqrt(low * high)
            good = self.law_feasible(v, middle)[0]
            low, high = np.where(good, middle, low), np.where(good, high, middle)
        return np.where(ok_low, self.law_feasible(v, low)[1], np.inf)

    def shortest(self):
        if self.a1 == 0:
            return float(self.shortest_for_rates(np.array([self.v0]))[0])
        end = np.sqrt(max(self.v0**2 + 2 * self.a1, 0.0))   # s' if the first phase lasted
        held = self.v0 + self.a1 * START_HOLD                 # s' after the least hold
        low, high = (held, end) if self.a1 > 0 else (max(end, 1e-3), held)
        rates = np.linspace(low, high, 81)
        for _ in range(5):
            durations = self.shortest_for_rates(rates)
            i = int(np.argmin(durations))
            rates = np.linspace(rates[max(i - 1, 0)], rates[min(i + 1, rates.size - 1)], 21)
        return float(np.min(durations))


def _replan(machine, sample):
    """(the levelling plan, the rest of its line from its state at ``sample`` as a problem)."""
    first = plan(_cartesian(machine, LEVELLING), "lspb")
    joints = first.joints
    x, y = first.tip[sample, :2]
    line = dataclasses.replace(LEVELLING, start=(float(x), float(y)))
    return first, dataclasses.replace(
        _cartesian(machine, line),
        boundary=BoundaryState(start_velocity=joints.qd[sample],
                               start_acceleration=joints.qdd[sample]))


@pytest.mark.parametrize("sample", [40, 200, 400])
def test_lspb_from_a_moving_start_is_the_shortest_trapezoid(machine, sample):
    """Replans from states of the levelling plan (accelerating, cruising, braking) onto the rest
    of the line: the start state is held (its acceleration for ``START_HOLD`` at least), and the
    duration is within 0.1 % of the brute-force search over the cruise rate and the brake,
    nothing over a limit."""
    first, problem = _replan(machine, sample)
    result = plan(problem, "lspb")
    np.testing.assert_allclose(result.joints.qd[0], first.joints.qd[sample], atol=1e-12)
    np.testing.assert_allclose(result.joints.qdd[0], first.joints.qdd[sample], atol=1e-9)
    trapezoid = result.diagnostics.trapezoids[0]
    oracle = MovingBruteForce(machine, problem, trapezoid.start_rate,
                              trapezoid.blend_acceleration).shortest()
    assert result.duration >= oracle * (1 - 1e-3)
    assert result.duration <= oracle * (1 + 1e-3), (result.duration, oracle)
    assert_valid_plan(problem, result, "lspb")      # every limit on a grid 20 times denser


def test_lspb_refuses_what_a_trapezoid_from_a_moving_start_cannot_hold(machine):
    _first, problem = _replan(machine, 100)
    shortest = plan(problem, "lspb").duration
    with pytest.raises(InvalidProblem) as error:        # a duration would stretch the start
        plan(dataclasses.replace(problem, duration=shortest * 1.1), "lspb")
    assert error.value.field == "duration" and error.value.limit == pytest.approx(shortest)
    with pytest.raises(InvalidProblem) as error:        # it ends at rest
        plan(dataclasses.replace(problem, boundary=dataclasses.replace(
            problem.boundary, end_velocity=np.array([0.0, 0.05, 0.0]))), "lspb")
    assert error.value.field == "end_velocity.stick"
