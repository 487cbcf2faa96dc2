"""Equation (21), quintic chains through waypoints, and the quintic planner."""

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from planning.errors import BudgetExceeded, Infeasible, InvalidProblem, Unreachable
from planning.interpolation.quintic import QuinticSpline, quintic_coefficients
from planning.planners import PLANNERS, plan
from planning.paths.tip_paths import LinePath
from planning.planners.problem import (BoundaryState, CartesianPath, JointPath, PlanProblem,
                                       RodLimits)
from tests import oracles
from tests.plan_checks import assert_valid_plan

DIG = np.radians([[0.0, -90.0, -60.0], [20.0, -60.0, -20.0]])
THREE = np.radians([[0.0, -90.0, -60.0], [20.0, -60.0, -20.0], [-10.0, -100.0, -90.0]])


def problem_for(machine, waypoints, **kwargs):
    return PlanProblem(machine=machine, path=JointPath(np.asarray(waypoints)),
                       limits=RodLimits.of(machine), **kwargs)


def polynomial(coefficients, t, order):
    """Evaluate sum a_k t^k (or its derivative) directly, as in (18)-(20)."""
    total = 0.0
    for k in range(order, 6):
        factor = np.prod(range(k - order + 1, k + 1)) if order else 1
        total = total + factor * coefficients[k] * t ** (k - order)
    return total


def test_equation_21_meets_all_six_boundary_conditions_at_any_t0():
    rng = np.random.default_rng(0)
    for _ in range(50):
        t0 = rng.uniform(-5, 5)
        tf = t0 + rng.uniform(0.2, 4)
        start, end = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
        a = quintic_coefficients(t0, tf, start, end)
        for t, values in ((t0, start), (tf, end)):
            for order in range(3):
                # (21) in absolute time: t^5 up to ~6e4 costs digits, hence 1e-6
                assert polynomial(a, t, order) == pytest.approx(values[order], abs=1e-6)


def test_rest_to_rest_quintic_is_the_textbook_minimum_jerk_profile():
    q0, qf, T = np.array([0.1, -1.0, 2.0]), np.array([0.9, -0.2, -1.0]), 2.5
    spline = QuinticSpline([0, T], [q0, qf], 0, 0, 0, 0)
    t = np.linspace(0, T, 101)
    s = t / T
    expected = q0 + (qf - q0) * (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
    assert np.abs(spline(t) - expected).max() < 1e-12


def test_waypoint_chain_passes_through_waypoints_and_is_continuous_to_snap():
    knots = np.array([0.0, 1.0, 2.5, 3.0])
    waypoints = np.array([[0, 0, 0], [1, 2, 3], [0, 1, 0], [0.5, 0.5, 0.5]], dtype=float)
    spline = QuinticSpline(knots, waypoints, [0.1, 0, 0], 0, 0, [0, 0.2, 0])
    assert np.abs(spline(knots) - waypoints).max() < 1e-12
    assert spline(knots[:1], 1)[0] == pytest.approx([0.1, 0, 0])
    assert spline(knots[-1:], 2)[0] == pytest.approx([0, 0.2, 0])
    eps = 1e-9
    for knot in knots[1:-1]:
        for order in range(4):
            left, right = spline(np.array([knot - eps, knot + eps]), order)
            assert np.abs(left - right).max() < 1e-5


def test_shortest_duration_puts_a_rod_limit_exactly_at_its_bound(machine):
    problem = problem_for(machine, DIG)
    result = plan(problem, "quintic")
    peaks = assert_valid_plan(problem, result, "quintic")
    ratio = max(np.max(peaks.speed / problem.limits.max_speed),
                np.max(peaks.acceleration / problem.limits.max_acceleration))
    assert 1 - 1e-4 < ratio <= 1
    assert result.duration == result.shortest_duration


def test_shortest_duration_scales_as_speed_and_acceleration_do(machine):
    """Rest to rest, halving the acceleration limit alone multiplies T by at most sqrt(2)."""
    base = plan(problem_for(machine, DIG), "quintic").duration
    slower = dataclasses.replace(problem_for(machine, DIG),
                                 limits=RodLimits.of(machine, max_acceleration=[0.25] * 3))
    assert plan(slower, "quintic").duration == pytest.approx(2 * base, rel=1e-4)


def test_given_duration_is_kept_and_too_short_names_the_shortest(machine):
    shortest = plan(problem_for(machine, DIG), "quintic").duration
    longer = plan(problem_for(machine, DIG, duration=2 * shortest), "quintic")
    assert longer.duration == pytest.approx(2 * shortest)
    assert_valid_plan(problem_for(machine, DIG, duration=2 * shortest), longer, "quintic")
    with pytest.raises(Infeasible) as info:
        plan(problem_for(machine, DIG, duration=0.5 * shortest), "quintic")
    assert info.value.field == "duration"
    assert info.value.limit == pytest.approx(shortest)
    assert f"{np.ceil(shortest * 1e4) / 1e4:.4f} s" in info.value.message


def test_boundary_states_are_honoured_and_the_search_finds_the_shortest(machine):
    boundary = BoundaryState(start_velocity=np.array([0.05, 0.0, -0.05]),
                             end_acceleration=np.array([0.0, 0.02, 0.0]))
    problem = problem_for(machine, THREE, boundary=boundary)
    result = plan(problem, "quintic")
    peaks = assert_valid_plan(problem, result, "quintic")
    assert result.joints.qd[0] == pytest.approx(boundary.start_velocity, abs=1e-12)
    assert result.joints.qdd[-1] == pytest.approx(boundary.end_acceleration, abs=1e-12)
    ratio = max(np.max(peaks.speed / problem.limits.max_speed),
                np.max(peaks.acceleration / problem.limits.max_acceleration))
    assert ratio > 1 - 1e-4
    with pytest.raises(Infeasible):
        plan(dataclasses.replace(problem, duration=result.duration * 0.98), "quintic")


PUMP_BOUND = [[-0.8467, -1.3564, -1.2965], [0.1756, -1.6812, -2.2336], [0.1964, -0.5875, -2.2979]]
"""Waypoints whose moving-start quintic is bound by the machine's pump flow at ~8.7 s (it took
61 dense checks, seconds, to find before the search went by a root from the rest-to-rest
duration)."""


def _pump_bound_problem(machine, **kwargs):
    limits = RodLimits.of(machine, max_pump_flow=machine.extras["pump_flow_m3ps"])
    return PlanProblem(machine=machine, path=JointPath(np.array(PUMP_BOUND)), limits=limits,
                       boundary=BoundaryState(start_velocity=np.array([0.1, 0.0, 0.0])),
                       **kwargs)


def test_a_moving_start_search_is_bound_by_the_pump_flow_it_finds(machine):
    """The shortest moving-start spline draws the pump flow limit, and no more: the pump flow
    from differences of the independent cylinder lengths of the returned motion on a 0.2 ms
    grid (the rod speeds and accelerations within their limits by ``assert_valid_plan``)."""
    problem = _pump_bound_problem(machine)
    result = plan(problem, "quintic")
    assert_valid_plan(problem, result, "quintic")
    t = np.linspace(0.0, result.duration, int(result.duration / 2e-4) + 1)
    lengths = oracles.cylinder_lengths(machine, result.motion.at(t)[0])
    speed = np.gradient(lengths, t, axis=0)[1:-1]
    pistons = np.array([c.piston_area for c in machine.cylinders])
    annuli = np.array([c.annulus_area for c in machine.cylinders])
    flow = (np.maximum(speed, 0) * pistons + np.maximum(-speed, 0) * annuli).sum(axis=1).max()
    limit = problem.limits.max_pump_flow
    assert limit * (1 - 1e-4) <= flow <= limit * (1 + 1e-6), (flow, limit)
    with pytest.raises(Infeasible):
        plan(dataclasses.replace(problem, duration=result.duration * 0.99), "quintic")


def test_a_moving_start_search_stops_at_the_plan_budget(machine):
    """A duration search stops at the plan's budget, naming it (it used to run on past it)."""
    for cartesian in (False, True):
        problem = _pump_bound_problem(machine, budget_s=1e-6)
        if cartesian:     # a Cartesian line from a moving state: the path speed's search
            first = plan(PlanProblem(machine, CartesianPath((LinePath(
                (3.5, -1.1), (1.0, -1.1), (-2.4435, -2.4435)),)), RodLimits.of(machine)),
                "quintic")
            k = first.joints.t.size // 2
            x, y, psi = first.tip[k]
            problem = PlanProblem(machine, CartesianPath((LinePath(
                (x, y), (0.8, -1.1), (psi, psi)),)), RodLimits.of(machine),
                boundary=BoundaryState(first.joints.qd[k], first.joints.qdd[k]), budget_s=1e-6)
        with pytest.raises(BudgetExceeded) as info:
            plan(problem, "quintic")
        assert info.value.field == "budget_s" and info.value.limit == 1e-6
        assert info.value.value >= 1e-6             # the time spent


def test_a_boundary_velocity_over_the_rod_limit_is_infeasible_at_any_duration(machine):
    boundary = BoundaryState(start_velocity=np.array([0.0, 2.0, 0.0]))
    with pytest.raises(Infeasible) as info:
        plan(problem_for(machine, DIG, boundary=boundary), "quintic")
    assert info.value.field == "start_velocity.stick"


def _oracle_rod_velocity(machine, q, qd, h=1e-6):
    """Rod velocities (m/s) of joint velocity qd at q: central differences of the lengths from
    independent vector geometry."""
    return (oracles.cylinder_lengths(machine, (q + h * qd)[None])[0]
            - oracles.cylinder_lengths(machine, (q - h * qd)[None])[0]) / (2 * h)


@pytest.mark.parametrize("method", ["quintic", "min_jerk"])
def test_boundary_velocities_meet_the_direction_and_pump_flow_limits_in_one_check(machine,
                                                                                  method):
    qd = np.array([0.1, 0.0, 0.0])
    rod = _oracle_rod_velocity(machine, DIG[0], qd)[0]      # the boom rod alone moves
    direction = "max_extend_speed" if rod > 0 else "max_retract_speed"
    area = (machine.cylinders[0].piston_area if rod > 0 else machine.cylinders[0].annulus_area)
    cases = [({direction: [0.9 * abs(rod), None, None]}, "start_velocity.boom"),
             ({"max_pump_flow": 0.9 * area * abs(rod)}, "start_velocity")]
    for limits, field in cases:
        problem = dataclasses.replace(problem_for(machine, DIG,
                                                  boundary=BoundaryState(start_velocity=qd)),
                                      limits=RodLimits.of(machine, **limits))
        with pytest.raises(Infeasible) as info:
            plan(problem, method)
        assert info.value.field == field
        assert info.value.value == pytest.approx(abs(rod) * (area if field == "start_velocity"
                                                             else 1.0), rel=1e-6)
    # within the limits by 10 %, the same boundary state plans
    relaxed = {direction: [1.1 * abs(rod), None, None], "max_pump_flow": 1.1 * area * abs(rod)}
    problem = dataclasses.replace(problem_for(machine, DIG,
                                              boundary=BoundaryState(start_velocity=qd)),
                                  limits=RodLimits.of(machine, **relaxed))
    assert plan(problem, method).joints.qd[0] == pytest.approx(qd, abs=1e-9)


def test_through_waypoints(machine):
    problem = problem_for(machine, THREE, sample_time=0.01)
    result = plan(problem, "quintic")
    assert_valid_plan(problem, result, "quintic")
    knots = np.concatenate([[0], np.cumsum(result.diagnostics.segment_durations)])
    middle = np.argmin(np.abs(result.joints.t - knots[1]))
    assert np.abs(result.joints.t[middle] - knots[1]) < 0.006


def test_bad_waypoints_are_named(machine):
    with pytest.raises(Unreachable) as info:
        plan(problem_for(machine, [[0, -1.5, -1.0], [0, -1.5, 2.0]]), "quintic")
    assert info.value.field == "path.waypoints.1.2"
    with pytest.raises(InvalidProblem) as info:
        plan(problem_for(machine, [[0, -1.5, -1.0], [0, -1.5, -1.0], [0.1, -1.5, -1.0]]),
             "quintic")
    assert info.value.field == "path.waypoints.1"


def test_a_chain_that_overshoots_a_joint_range_is_refused(machine):
    low, high = machine.joint_limits[0]
    waypoints = [[high - 1e-3, -1.5, -1.0], [low + 0.1, -1.5, -1.0], [high - 1e-3, -1.5, -1.0],
                 [low + 0.1, -1.5, -1.0]]
    with pytest.raises(Unreachable) as info:
        plan(problem_for(machine, waypoints), "quintic")
    assert "leaves the boom joint range" in info.value.message


def test_too_many_samples_names_the_sample_time(machine):
    with pytest.raises(InvalidProblem) as info:
        plan(problem_for(machine, DIG, duration=100.0, sample_time=1e-4, max_samples=1000),
             "quintic")
    assert info.value.field == "sample_time"


def test_limit_overrides_may_only_tighten(machine):
    with pytest.raises(InvalidProblem) as info:
        RodLimits.of(machine, max_speed=[None, 0.9, None])
    assert info.value.field == "limits.max_speed.stick" and info.value.limit == 0.5


def test_unknown_method_is_named(machine):
    with pytest.raises(InvalidProblem) as info:
        plan(problem_for(machine, DIG), "no-such-method")
    assert info.value.field == "method" and info.value.limit == sorted(PLANNERS)


def test_planning_never_imports_the_web_stack():
    code = ("import sys, planning.planners, planning.machine.catalog, planning.trajectory; "
            "print(any(m.split('.')[0] in ('fastapi', 'pydantic', 'starlette') for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
