"""TOPP-RA against an independent phase-plane integration, and joint paths of many waypoints.

The reference (``oracles.time_optimal_duration``) integrates the phase plane at 20,001 points
with rod coefficients from finite differences of the circle-intersection geometry
(``oracles.cylinder_lengths``) along the path, itself from plane geometry (``oracles.tip_inverse``)
for tip paths: nothing of the planner's linkage, jets, grid or toppra.
"""

import numpy as np
import pytest
from scipy.interpolate import make_interp_spline

from application.convert import plan_problem
from application.schemas.plan import PlanRequest
from application.settings import ApplicationSettings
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


def _tip_spline_through(waypoints, bucket_length):
    """The tip pose (x, y, psi) of s along a Cartesian spline as the API defines it: the C4
    quintic through the waypoints, s the cumulative chord length in (x, y, l3 psi) (l3 the
    bucket's length, |O3 tip|), natural ends (restated here from that definition)."""
    scaled = np.asarray(waypoints) * np.array([1.0, 1.0, bucket_length])
    chords = np.linalg.norm(np.diff(scaled, axis=0), axis=1)
    knots = np.concatenate([[0.0], np.cumsum(chords)]) / chords.sum()
    natural = [(3, np.zeros(3)), (4, np.zeros(3))]
    spline = make_interp_spline(knots, waypoints, k=5, bc_type=(natural, natural))
    return lambda s: spline(s).T


def oracle_lengths(machine, path):
    """(M,) s -> (M, 3) cylinder lengths along ``path`` from the oracles' geometry."""
    if isinstance(path, JointPath):
        spline = _spline_through(path.waypoints)
        return lambda s: oracles.cylinder_lengths(machine, spline(s))
    (segment,) = path.segments
    pose = (_tip_spline_through(segment.waypoints, machine.segment_lengths[2])
            if isinstance(segment, SplinePath) else segment.pose)
    return lambda s: oracles.cylinder_lengths(machine, oracles.tip_inverse(machine, *pose(s)))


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


def random_tip_walk(machine, count, seed):
    """``count`` tip waypoints (x m, y m, psi rad), a random walk from (2.8, -1.1, -2.4) with
    steps of up to 0.15 m and 0.15 rad (``seed``s whose spline stays in reach)."""
    rng = np.random.default_rng(seed)
    points = [np.array([2.8, -1.1, -2.4])]
    while len(points) < count:
        points.append(points[-1] + rng.uniform(-0.15, 0.15, 3))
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


TIP_WALKS = {"12 waypoints": (12, 1, {}, 40001),
             "12, by direction": (12, 2, {"max_extend_speed": [0.2, None, 0.3],
                                          "max_retract_speed": [None, 0.1, None]}, 40001),
             "20 waypoints": (20, 4, {}, 80001),
             "30 waypoints": (30, 3, {}, 100001),
             "30, pump flow": (30, 6, {"max_pump_flow": 1.2e-3}, 100001)}
"""Random tip walks (``random_tip_walk``: waypoints, seed), their limits and the oracle's points."""


def tip_walk_path(machine, count, seed) -> CartesianPath:
    return CartesianPath((SplinePath(random_tip_walk(machine, count, seed),
                                     machine.segment_lengths[2]),))


@pytest.mark.parametrize("walk", sorted(TIP_WALKS))
def test_toppra_on_tip_splines_through_many_waypoints_is_within_half_a_percent(machine, walk):
    """Issue 12 item 3 on Cartesian splines: with 32 grid points per waypoint interval these
    were 0.60-1.41 % above the optimum (where the rows' bound on s'' varies fast along the path,
    near its bends, the law's constant s'' per interval costs time); the grid now follows where
    it does (``time_optimal._gain_cuts``). Held to 0.4 %, a margin under the goal."""
    count, seed, limits, points = TIP_WALKS[walk]
    path = tip_walk_path(machine, count, seed)
    limits = RodLimits.of(machine, **limits)
    result = plan(PlanProblem(machine, path, limits), "toppra")
    optimum = oracle_duration(machine, path, limits, points)
    assert optimum * (1 - 1e-3) <= result.duration <= optimum * 1.004, (result.duration, optimum)
    assert result.diagnostics.toppra[0].retimed_by == 1.0     # never stretched
    # within the limits between grid points: tests/planning/test_peaks.py, against the motion


CYLINDER_WAYPOINTS = [[1.6517671278870862, 1.9235887167464891, 1.2726458882459226],
                      [1.6646620806082995, 1.9968392723210693, 1.1863049322423507],
                      [1.627921279305082, 1.912604273787262, 1.3800719506694794],
                      [1.5920000844151578, 1.8909258561394595, 1.5115164584491976],
                      [1.5812465531683966, 1.8222694915763473, 1.5315450280767426],
                      [1.676198690978402, 2.011428718869186, 1.3706143378231967],
                      [1.683429703712367, 2.0202836756940634, 1.4134438107997818],
                      [1.6020148780211738, 1.8734359087020538, 1.5212531471588435]]
"""Eight cylinder-length waypoints (m; FINDINGS F19: 0.67 % above the optimum with 8 grid points
per interval)."""


def joint_angles_by_bisection(machine, lengths):
    """(M, 3) joint angles (rad) whose cylinder lengths by the oracles' vector geometry are
    ``lengths`` (M, 3) m: each length depends on its own joint alone and is monotonic over its
    range, so bisection on it converges."""
    low, high = (np.tile(machine.joint_limits[:, k], (len(lengths), 1)) for k in (0, 1))
    rising = np.diff(oracles.cylinder_lengths(machine, machine.joint_limits.T), axis=0)[0] > 0
    for _ in range(60):
        middle = 0.5 * (low + high)
        short = (oracles.cylinder_lengths(machine, middle) < lengths) == rising
        low, high = np.where(short, middle, low), np.where(short, high, middle)
    return 0.5 * (low + high)


@pytest.mark.parametrize("limits_case", ["machine", "by-direction"])
def test_toppra_through_cylinder_waypoints_is_within_half_a_percent(machine, limits_case):
    """FINDINGS F19, through the API's cylinder-length waypoints (``path.kind`` "cylinders"):
    the reference inverts them by the oracles' geometry and restates the spline through the
    joint angles (``_spline_through``)."""
    limits = {"dynamics": False, **{key: dict(zip(("boom", "stick", "bucket"), value))
                                    for key, value in LIMITS[limits_case].items()}}
    body = {"path": {"kind": "cylinders", "waypoints": CYLINDER_WAYPOINTS}, "method": "toppra",
            "limits": {key: ({name: v for name, v in value.items() if v is not None}
                             if isinstance(value, dict) else value)
                       for key, value in limits.items()}}
    problem = plan_problem(PlanRequest.model_validate(body), machine, ApplicationSettings())
    result = plan(problem, "toppra")
    joints = JointPath(joint_angles_by_bisection(machine, np.array(CYLINDER_WAYPOINTS)))
    optimum = oracle_duration(machine, joints, problem.limits, 80001)
    assert optimum * (1 - 1e-3) <= result.duration <= optimum * 1.004, (result.duration, optimum)
    assert result.diagnostics.toppra[0].retimed_by == 1.0
