"""TOPP-RA against an independent phase-plane integration, and joint paths of many waypoints.

The reference (``oracles.time_optimal_duration``) integrates the phase plane at 20,001 points
with rod coefficients from finite differences of the circle-intersection geometry
(``oracles.cylinder_lengths``) along the path, itself from plane geometry (``oracles.tip_inverse``)
for tip paths: nothing of the planner's linkage, jets, grid or toppra.
"""

import numpy as np
import pytest
from scipy.interpolate import make_interp_spline

from planning.errors import Unreachable
from planning.paths.tip_paths import SplinePath
from planning.planners import plan
from planning.planners.problem import CartesianPath, JointPath, PlanProblem, RodLimits
from tests import oracles
from tests.plan_checks import assert_valid_plan
from tests.planning.test_paths import DIGGING, LEVELLING

ORACLE_POINTS = 20001

TIP_SPLINE = np.array([[3.5, -1.1, -2.4], [2.9, -1.5, -2.5], [2.2, -1.4, -2.7],
                       [1.5, -1.1, -2.9]])
JOINT_SPLINE = np.radians([[0, -90, -60], [20, -60, -20], [-10, -100, -90], [10, -70, -40]])


def _spline_through(waypoints):
    """q(s) of a joint path as the API defines it: the C4 quintic through the waypoints, s the
    cumulative chord length in joint space, natural ends (restated here from that definition)."""
    chords = np.linalg.norm(np.diff(waypoints, axis=0), axis=1)
    knots = np.concatenate([[0.0], np.cumsum(chords)]) / chords.sum()
    natural = [(3, np.zeros(3)), (4, np.zeros(3))]
    return make_interp_spline(knots, waypoints, k=5, bc_type=(natural, natural))


def oracle_lengths(machine, path):
    """(M,) s -> (M, 3) cylinder lengths along ``path`` from the oracles' geometry."""
    if isinstance(path, JointPath):
        spline = _spline_through(path.waypoints)
        return lambda s: oracles.cylinder_lengths(machine, spline(s))
    (segment,) = path.segments
    return lambda s: oracles.cylinder_lengths(machine, oracles.tip_inverse(
        machine, *segment.pose(s)))


def oracle_duration(machine, path, limits, points=ORACLE_POINTS):
    s = np.linspace(0.0, 1.0, points)
    c1, c2 = oracles.rod_coefficients_by_differences(oracle_lengths(machine, path), s)
    return oracles.time_optimal_duration(
        s, c1, c2, limits.max_acceleration, limits.max_extend_speed, limits.max_retract_speed,
        [c.piston_area for c in machine.cylinders], [c.annulus_area for c in machine.cylinders],
        limits.max_pump_flow)


def paths(machine):
    return {"line": CartesianPath((LEVELLING,)), "parabola": CartesianPath((DIGGING,)),
            "tip-spline": CartesianPath((SplinePath(TIP_SPLINE, machine.segment_lengths[2]),)),
            "joint-spline": JointPath(JOINT_SPLINE)}


LIMITS = {
    "machine": {},
    "by-direction": {"max_extend_speed": [0.05, None, 0.3], "max_retract_speed": [None, 0.2, None]},
    "pump-flow": {"max_pump_flow": 1.5e-3, "max_acceleration": [0.6, None, 0.8]},
}


@pytest.mark.parametrize("limits_case", sorted(LIMITS))
@pytest.mark.parametrize("kind", ["line", "parabola", "tip-spline", "joint-spline"])
def test_toppra_is_within_half_a_percent_of_the_phase_plane_optimum(machine, kind, limits_case):
    path = paths(machine)[kind]
    limits = RodLimits.of(machine, **LIMITS[limits_case])
    problem = PlanProblem(machine, path, limits)
    result = plan(problem, "toppra")
    optimum = oracle_duration(machine, path, limits)
    assert optimum * (1 - 1e-3) <= result.duration <= optimum * 1.005, (result.duration, optimum)
    assert result.diagnostics.toppra[0].retimed_by == 1.0     # never stretched
    assert_valid_plan(problem, result, "toppra")


def random_walk(machine, count, seed):
    """``count`` joint waypoints (rad), a random walk with steps of up to 0.15 rad per joint,
    kept 0.3 rad inside the ranges."""
    rng = np.random.default_rng(seed)
    low, high = machine.joint_limits[:, 0] + 0.3, machine.joint_limits[:, 1] - 0.3
    points = [rng.uniform(low, high)]
    while len(points) < count:
        points.append(np.clip(points[-1] + rng.uniform(-0.15, 0.15, 3), low, high))
    return np.array(points)


WALKS = {"12 waypoints": (12, 1, {}, 40001),
         "12, extend speeds": (12, 2, {"max_extend_speed": [0.2, None, 0.3]}, 40001),
         "40 waypoints": (40, 3, {}, 80001),
         "40, pump flow": (40, 4, {"max_pump_flow": 1.2e-3}, 80001),
         "100 waypoints": (100, 5, {}, 100001)}
"""Random joint walks (``random_walk``: waypoints, seed), their limits and the oracle's points
(the phase plane's error falls as 1 / points: it needs more the longer the path)."""


@pytest.mark.parametrize("walk", sorted(WALKS))
def test_toppra_on_random_joint_walks_is_within_half_a_percent_of_the_optimum(machine, walk):
    """FINDINGS F13: 8 grid points per waypoint interval were 0.66-0.81 % above the optimum on
    these walks (TOPP-RA's constant s'' per interval costs time in proportion to its length where
    an acceleration limit binds)."""
    count, seed, limits, points = WALKS[walk]
    path = JointPath(random_walk(machine, count, seed))
    limits = RodLimits.of(machine, **limits)
    result = plan(PlanProblem(machine, path, limits), "toppra")
    optimum = oracle_duration(machine, path, limits, points)
    assert optimum * (1 - 1e-3) <= result.duration <= optimum * 1.005, (result.duration, optimum)
    assert result.diagnostics.toppra[0].retimed_by == 1.0     # never stretched


@pytest.mark.parametrize("method", ["toppra", "quintic", "lspb"])
@pytest.mark.parametrize("count", [3, 4, 12, 100, 1000])
def test_random_joint_paths_stay_in_range_and_within_limits_or_are_refused(machine, method,
                                                                          count):
    waypoints = random_walk(machine, count, seed=count)
    problem = PlanProblem(machine, JointPath(waypoints), RodLimits.of(machine),
                          sample_time={1000: 0.02, 100: 0.0025}.get(count, 0.005))
    low, high = machine.joint_limits[:, 0], machine.joint_limits[:, 1]
    try:
        result = plan(problem, method)
    except Unreachable as error:
        # refused: the spline (or the quintic in time) through them does leave a range, at the
        # joint and by the range the error names
        assert method != "lspb"        # straight segments between in-range points stay inside
        assert error.field == "path.waypoints"
        j = [list(r) for r in machine.joint_limits].index(list(error.limit))
        if method == "toppra":
            q = _spline_through(waypoints)(np.linspace(0.0, 1.0, 200 * count + 1))
            assert np.any(q[:, j] < low[j] - 1e-9) or np.any(q[:, j] > high[j] + 1e-9)
        return
    q = result.joints.q
    assert np.all(q >= low - 1e-12) and np.all(q <= high + 1e-12)
    lengths = oracles.cylinder_lengths(machine, q)
    strokes = np.array([[c.min_length, c.max_length] for c in machine.cylinders])
    assert np.all(lengths >= strokes[:, 0] - 1e-9) and np.all(lengths <= strokes[:, 1] + 1e-9)
    if count <= 100:
        assert_valid_plan(problem, result, method)
    else:      # the samples' rod speeds by finite differences of the oracle's lengths
        speed = np.gradient(lengths, result.joints.t, axis=0)
        assert np.all(np.abs(speed) <= problem.limits.max_speed * 1.01)
        assert np.all(result.peaks.speed <= problem.limits.max_speed * (1 + 1e-9))
        assert np.all(result.peaks.acceleration <= problem.limits.max_acceleration * (1 + 1e-9))


def oracle_rod_velocities(machine, result, step=1e-6):
    """(N, 3) rod velocities (m/s) of the returned motion at its sample times: central differences
    (``step`` s) of the oracles' cylinder lengths of ``result.motion`` (about 1e-9 m/s of error
    away from the law's knots and the ends)."""
    t = np.clip(result.joints.t, step, result.duration - step)
    ahead, behind = (oracles.cylinder_lengths(machine, result.motion.at(t + d)[0])
                     for d in (step, -step))
    return (ahead - behind) / (2.0 * step)


def pump_flow(machine, velocity):
    """(N,) the pump flow (m^3/s) of rod velocities (N, 3): piston area extending, annulus area
    retracting."""
    pistons = np.array([c.piston_area for c in machine.cylinders])
    annuli = np.array([c.annulus_area for c in machine.cylinders])
    return np.sum(np.where(velocity >= 0, pistons * velocity, -annuli * velocity), axis=1)


@pytest.mark.parametrize("method", ["toppra", "quintic"])
def test_the_pump_flow_holds_where_a_rod_changes_direction(machine, method):
    """FINDINGS F12: where the boom rod changes direction (0.0035 m/s at the peak) the flow's
    area switches and its slope jumps; TOPP-RA returned 7 samples 0.16 % over the flow limit, its
    summary 1e-9 below the limit. The flow is the largest of eight smooth flows (one area per rod
    each), searched as such (``peaks.FLOW_BRANCHES``)."""
    limit = 1.2e-3
    problem = PlanProblem(machine, JointPath(random_walk(machine, 40, seed=4)),
                          RodLimits.of(machine, max_pump_flow=limit), sample_time=0.002)
    result = plan(problem, method)
    by_geometry = pump_flow(machine, oracle_rod_velocities(machine, result))
    assert by_geometry.max() <= limit * (1 + 1e-7), by_geometry.max() / limit - 1
    own = pump_flow(machine, result.cylinders.velocity)
    assert np.abs(own - by_geometry)[1:-1].max() <= 1e-7 * limit
    assert own.max() <= result.peaks.pump_flow <= limit * (1 + 1e-9)
    if method == "toppra":
        assert result.diagnostics.toppra[0].retimed_by == 1.0     # never stretched
