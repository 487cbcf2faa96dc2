"""Cartesian paths followed exactly, and the LSPB time law, against analytic oracles."""

import dataclasses

import numpy as np
import pytest

from planning.errors import Infeasible, InvalidProblem, Unreachable
from planning.interpolation.time_laws import TrapezoidLaw
from planning.paths.joint_paths import TipFollowingPath
from planning.paths.tip_paths import LinePath, ParabolaPath, SplinePath
from planning.planners import plan
from planning.planners.problem import CartesianPath, JointPath, PlanProblem, RodLimits
from tests import oracles
from tests.plan_checks import assert_valid_plan

PSI = np.radians(-140.0)
LEVELLING = LinePath((3.5, -1.1), (1.0, -1.1), (PSI, PSI))
DIGGING = ParabolaPath((3.6, -1.1), (1.6, -1.1), 0.5, (np.radians(-110.0), np.radians(-180.0)))
METHODS = ("quintic", "lspb")


def cartesian(machine, *segments, **kwargs):
    return PlanProblem(machine=machine, path=CartesianPath(tuple(segments)),
                       limits=RodLimits.of(machine), **kwargs)


def tip_of(machine, result):
    return oracles.world_pins(machine, result.joints.q)["tip"]


@pytest.mark.parametrize("method", METHODS)
def test_levelling_keeps_the_teeth_on_the_line(machine, method):
    problem = cartesian(machine, LEVELLING)
    result = plan(problem, method)
    assert_valid_plan(problem, result, method)
    tip = tip_of(machine, result)
    assert np.abs(tip[:, 1] + 1.1).max() < 1e-8                      # on the line y = -1.1
    assert np.abs(result.tip[:, 2] - PSI).max() < 1e-12                # bucket angle constant
    assert tip[0] == pytest.approx([3.5, -1.1], abs=1e-12)
    assert tip[-1] == pytest.approx([1.0, -1.1], abs=1e-12)
    assert np.all(np.diff(tip[:, 0]) <= 1e-12)                         # never backwards
    assert result.diagnostics.max_path_error < 1e-8


@pytest.mark.parametrize("method", METHODS)
def test_digging_keeps_the_teeth_on_the_parabola(machine, method):
    problem = cartesian(machine, DIGGING)
    result = plan(problem, method)
    assert_valid_plan(problem, result, method)
    x, y = tip_of(machine, result).T
    u = (x - 3.6) / (1.6 - 3.6)
    assert np.abs(y - (-1.1 - 4 * 0.5 * u * (1 - u))).max() < 1e-8   # y(u) of the parabola
    assert np.all(np.diff(u) >= -1e-12)
    assert u[0] == pytest.approx(0, abs=1e-12) and u[-1] == pytest.approx(1, abs=1e-12)
    psi = result.tip[:, 2]
    assert np.abs(psi - (np.radians(-110) + u * np.radians(-70))).max() < 1e-8


@pytest.mark.parametrize("method", METHODS)
def test_boundary_velocities_are_zero(machine, method):
    result = plan(cartesian(machine, DIGGING), method)
    for array in (result.joints.qd, result.cylinders.velocity):
        assert np.abs(array[[0, -1]]).max() < 1e-12


def test_lspb_is_faster_than_the_quintic_on_the_presets(machine):
    for path in (LEVELLING, DIGGING):
        quintic = plan(cartesian(machine, path), "quintic").duration
        lspb = plan(cartesian(machine, path), "lspb").duration
        assert lspb < quintic


def test_lspb_is_faster_than_the_quintic_in_joint_space(machine):
    problem = PlanProblem(machine, JointPath(np.radians([[0, -90, -60], [20, -60, -20]])),
                          RodLimits.of(machine))
    assert plan(problem, "lspb").duration < plan(problem, "quintic").duration


@pytest.mark.parametrize("method", METHODS)
def test_some_rod_limit_is_reached_at_the_shortest_duration(machine, method):
    problem = cartesian(machine, DIGGING)
    result = plan(problem, method)
    ratio = max(np.max(result.peaks.speed / problem.limits.max_speed),
                np.max(result.peaks.acceleration / problem.limits.max_acceleration))
    assert 1 - 1e-3 < ratio <= 1


@pytest.mark.parametrize("method", METHODS)
def test_a_longer_duration_is_the_same_path_slower(machine, method):
    fastest = plan(cartesian(machine, DIGGING), method)
    slower = plan(cartesian(machine, DIGGING, duration=2 * fastest.duration), method)
    assert slower.duration == pytest.approx(2 * fastest.duration)
    assert slower.peaks.speed == pytest.approx(fastest.peaks.speed / 2, rel=1e-6)
    assert slower.peaks.acceleration == pytest.approx(fastest.peaks.acceleration / 4, rel=1e-6)
    with pytest.raises(Infeasible) as info:
        plan(cartesian(machine, DIGGING, duration=0.5 * fastest.duration), method)
    assert info.value.limit == pytest.approx(fastest.duration)


def test_lspb_joint_trapezoids_finish_together(machine):
    waypoints = np.radians([[0, -90, -60], [20, -60, -20]])
    problem = PlanProblem(machine, JointPath(waypoints), RodLimits.of(machine))
    result = plan(problem, "lspb")
    assert_valid_plan(problem, result, "lspb")
    progress = (result.joints.q - waypoints[0]) / (waypoints[1] - waypoints[0])
    assert np.abs(progress - progress[:, :1]).max() < 1e-12      # one s(t) for all joints
    speed = np.abs(result.joints.qd[:, 0])
    cruising = speed > speed.max() * (1 - 1e-9)
    assert cruising.sum() > 10                                   # a real linear segment


def test_trapezoid_law_is_a_trapezoid():
    law, duration = TrapezoidLaw.from_rates(0.8, 2.0)
    assert duration == pytest.approx(1 / 0.8 + 0.8 / 2.0)
    tau = np.linspace(0, 1, 10001)
    s, ds, dds, _ = law.unit(tau)
    assert s[0] == 0 and s[-1] == pytest.approx(1)
    assert np.all(np.diff(s) >= 0)
    assert ds.max() * 1 == pytest.approx(0.8 * duration)       # cruise rate in unit time
    assert np.gradient(s, tau)[1:-1] == pytest.approx(ds[1:-1], abs=1e-3)
    triangle, t2 = TrapezoidLaw.from_rates(10.0, 1.0)
    assert triangle.blend == 0.5 and t2 == pytest.approx(2.0)


@pytest.mark.parametrize("interpolation", ["spline", "segments"])
def test_cartesian_waypoints(machine, interpolation):
    points = np.array([[3.5, -1.1, -2.4], [2.5, -1.4, -2.6], [1.5, -1.1, -2.9]])
    if interpolation == "spline":
        segments = (SplinePath(points, machine.segment_lengths[2]),)
    else:
        segments = tuple(LinePath(tuple(a[:2]), tuple(b[:2]), (a[2], b[2]))
                         for a, b in zip(points[:-1], points[1:]))
    for method in METHODS:
        problem = cartesian(machine, *segments)
        result = plan(problem, method)
        assert_valid_plan(problem, result, method)
        tip = tip_of(machine, result)
        for point in points:      # passes through every waypoint
            assert np.min(np.hypot(*(tip - point[:2]).T)) < 0.02
        assert tip[0] == pytest.approx(points[0, :2], abs=1e-12)
        assert tip[-1] == pytest.approx(points[-1, :2], abs=1e-12)
        assert result.diagnostics.max_path_error < 1e-8


def test_spline_passes_exactly_through_its_waypoints(machine):
    points = np.array([[3.5, -1.1, -2.4], [2.5, -1.4, -2.6], [1.5, -1.1, -2.9]])
    spline = SplinePath(points, machine.segment_lengths[2])
    x, y, psi = spline.pose(np.array([0.0, 1.0]))
    assert [x[0], y[0], psi[0]] == pytest.approx(points[0])
    assert [x[1], y[1], psi[1]] == pytest.approx(points[2])


def test_path_derivatives_match_finite_differences(machine):
    path = TipFollowingPath(machine, DIGGING)
    s = np.linspace(0.01, 0.99, 500)
    q, qs, qss, qsss = path.derivatives(s)
    h = 1e-5
    q_plus, qs_plus, qss_plus, _ = path.derivatives(s + h)
    q_minus, qs_minus, qss_minus, _ = path.derivatives(s - h)
    assert np.abs((q_plus - q_minus) / (2 * h) - qs).max() < 1e-7
    assert np.abs((qs_plus - qs_minus) / (2 * h) - qss).max() < 1e-6
    assert np.abs((qss_plus - qss_minus) / (2 * h) - qsss).max() < 1e-5


def test_unreachable_paths_name_the_first_failing_point(machine):
    far = LinePath((6.0, -1.1), (1.0, -1.1), (PSI, PSI))
    with pytest.raises(Unreachable) as info:
        plan(cartesian(machine, far), "quintic")
    assert info.value.field == "path" and info.value.value == pytest.approx([6.0, -1.1])
    assert "reachable is" in info.value.message


def test_out_of_stroke_paths_name_the_point_and_cylinder(machine):
    # reachable all along, but near its end the stick would fold past the end of its cylinder
    upright = LinePath((3.6, -1.1), (1.0, -1.1), (np.radians(-90), np.radians(-90)))
    with pytest.raises(Unreachable) as info:
        plan(cartesian(machine, upright), "lspb")
    x, y = info.value.value
    assert y == pytest.approx(-1.1) and 1.0 < x < 1.5
    assert "stick cylinder" in info.value.message and "stroke" in info.value.message


def test_cartesian_paths_refuse_boundary_velocities(machine):
    from planning.planners.problem import BoundaryState
    problem = dataclasses.replace(cartesian(machine, DIGGING),
                                  boundary=BoundaryState(start_velocity=np.array([0.1, 0, 0])))
    with pytest.raises(InvalidProblem):
        plan(problem, "quintic")
