"""LSPB is the shortest trapezoid: against a brute-force search over the blend length and the
duration that checks every limit in the time domain, written here without the planner's code.

The oracle's rod coefficients come from independent vector geometry (``tests.oracles``): rod
lengths L(s) on a fine grid of the path parameter, differentiated numerically, so rod velocity
= L_s s' and rod acceleration = L_ss s'^2 + L_s s''. A trapezoid (cruise rate v, blend acceleration
a) is sampled in time (s'' = a, then s' = v, then s'' = -a; a triangle when v^2 >= a) and kept
only if every rod speed by direction, rod acceleration and the pump flow hold at every sample.
"""

import dataclasses

import numpy as np
import pytest

from planning.errors import InvalidProblem, PlanningError
from planning.kinematics.tip import tip_pose
from planning.paths.joint_paths import StraightJointPath, TipFollowingPath
from planning.paths.tip_paths import SplinePath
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


class BruteForce:
    """The shortest trapezoid along a path q(s), s in [0, 1], by grid search in (v, a)."""

    def __init__(self, machine, path, limits):
        s = np.linspace(0.0, 1.0, ORACLE_POINTS)
        lengths = oracles.cylinder_lengths(machine, path.derivatives(s, order=2)[0])
        self.s = s
        self.first = np.gradient(lengths, s, axis=0, edge_order=2)
        self.second = np.gradient(self.first, s, axis=0, edge_order=2)
        self.limits = limits

    def feasible(self, v, a, points=TIME_POINTS):
        """(R,) True where the trapezoid (v[r], a[r]) holds every limit at every time sample."""
        v = np.minimum(v, np.sqrt(a))                   # a triangle peaks at sqrt(a)
        blend = v / a
        duration = 1.0 / v + blend
        u = np.linspace(0.0, 1.0, points)
        t = np.concatenate([u[None, :] * duration[:, None],
                            np.stack([blend * (1 - 1e-12), blend * (1 + 1e-12),
                                      duration - blend * (1 - 1e-12),
                                      duration - blend * (1 + 1e-12)], axis=1)], axis=1)
        t = np.clip(t, 0.0, duration[:, None])
        v_, a_, tb, T = v[:, None], a[:, None], blend[:, None], duration[:, None]
        rising, falling = t < tb, t > T - tb
        s = np.where(rising, 0.5 * a_ * t**2,
                     np.where(falling, 1.0 - 0.5 * a_ * (T - t) ** 2,
                              0.5 * a_ * tb**2 + v_ * (t - tb)))
        sd = np.where(rising, a_ * t, np.where(falling, a_ * (T - t), v_))
        sdd = np.where(rising, a_, np.where(falling, -a_, 0.0))
        # rod coefficients at s, linear between the oracle's grid points
        position = np.clip(s, 0.0, 1.0) * (self.s.size - 1)
        i = np.minimum(position.astype(int), self.s.size - 2)
        w = (position - i)[..., None]
        c1 = self.first[i] * (1 - w) + self.first[i + 1] * w           # (R, P, 3)
        c2 = self.second[i] * (1 - w) + self.second[i + 1] * w
        sd, sdd = sd[..., None], sdd[..., None]
        rod_velocity = c1 * sd
        rod_acceleration = c2 * sd**2 + c1 * sdd
        limits = self.limits
        ok = np.all(rod_velocity <= limits.max_extend_speed, axis=(1, 2))
        ok &= np.all(-rod_velocity <= limits.max_retract_speed, axis=(1, 2))
        ok &= np.all(np.abs(rod_acceleration) <= limits.max_acceleration, axis=(1, 2))
        if limits.max_pump_flow is not None:
            flow = (np.maximum(rod_velocity, 0.0) @ limits.piston_area
                    + np.maximum(-rod_velocity, 0.0) @ limits.annulus_area)
            ok &= np.all(flow <= limits.max_pump_flow, axis=1)
        return ok, duration

    def shortest_for_blends(self, blends, low=1e-3, high=1e4, points=TIME_POINTS):
        """(R,) shortest feasible duration (s) of the trapezoid whose blends last the fraction
        ``blends`` (R,) of it: bisection on the duration T, with v = 1 / ((1 - b) T) and
        a = v / (b T). Slowing a trapezoid of fixed shape down only lowers its rod speeds and
        accelerations, so feasibility is monotone in T."""
        low, high = np.full(blends.size, low), np.full(blends.size, high)
        while np.max(high / low) > 1 + 1e-8:
            middle = np.sqrt(low * high)
            v = 1.0 / ((1.0 - blends) * middle)
            good = self.feasible(v, v / (blends * middle), points)[0]
            low, high = np.where(good, low, middle), np.where(good, middle, high)
        return high

    def shortest(self):
        """Shortest feasible duration (s) over blend fractions: a grid of (0, 1/2], then grids
        zoomed around the best one."""
        durations = self.shortest_for_blends(np.linspace(0.0, 0.5, 101)[1:], points=1000)
        blends = np.linspace(0.0, 0.5, 101)[1:]
        i = int(np.argmin(durations))
        for zoom in 0.01 / 4**np.arange(5):   # each grid spans 4 steps of the one before
            best, shortest = blends[i], durations[i]
            blends = np.clip(best + np.linspace(-zoom, zoom, 33), 1e-6, 0.5)
            durations = self.shortest_for_blends(blends, 0.8 * shortest, 1.25 * shortest)
            i = int(np.argmin(durations))
        return durations[i]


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
}


def _oracle_path(machine, problem):
    if isinstance(problem.path, JointPath):
        return StraightJointPath(*problem.path.waypoints)
    return TipFollowingPath(machine, problem.path.segments[0])


@pytest.mark.parametrize("case", list(CASES))
def test_lspb_is_the_shortest_trapezoid_within_a_tenth_of_a_percent(machine, case):
    problem = CASES[case](machine)
    result = plan(problem, "lspb")
    assert_valid_plan(problem, result, "lspb")
    reference = BruteForce(machine, _oracle_path(machine, problem), problem.limits).shortest()
    assert result.duration <= reference * (1 + 1e-3), (result.duration, reference)
    # and not shorter than a trapezoid can be (the brute force's grid is finer than 1e-3)
    assert result.duration >= reference * (1 - 1e-3), (result.duration, reference)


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
    reference = BruteForce(machine, _oracle_path(machine, problem), problem.limits).shortest()
    assert reference * (1 - 1e-3) <= result.duration <= reference * (1 + 1e-3)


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

    def __init__(self, machine, path, limits, v0, a1):
        super().__init__(machine, path, limits)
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
        position = np.clip(s, 0.0, 1.0) * (self.s.size - 1)
        i = np.minimum(position.astype(int), self.s.size - 2)
        w = (position - i)[..., None]
        c1 = self.first[i] * (1 - w) + self.first[i + 1] * w
        c2 = self.second[i] * (1 - w) + self.second[i + 1] * w
        rod_velocity = c1 * sd[..., None]
        rod_acceleration = c2 * sd[..., None]**2 + c1 * sdd[..., None]
        limits = self.limits
        ok = (tc >= 0) & (v > 0)
        ok &= np.all(rod_velocity <= limits.max_extend_speed, axis=(1, 2))
        ok &= np.all(-rod_velocity <= limits.max_retract_speed, axis=(1, 2))
        ok &= np.all(np.abs(rod_acceleration) <= limits.max_acceleration, axis=(1, 2))
        return ok, duration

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
    path = TipFollowingPath(machine, problem.path.segments[0])
    oracle = MovingBruteForce(machine, path, problem.limits, trapezoid.start_rate,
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
