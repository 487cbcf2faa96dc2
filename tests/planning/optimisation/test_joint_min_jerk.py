"""Joint-space minimum jerk: against the closed-form quintic, the quintic planner, the limits."""

import threading

import numpy as np
import pytest

from planning.errors import BudgetExceeded, Infeasible, InvalidProblem, Unreachable
from planning.interpolation.quintic import QuinticSpline
from planning.optimisation import solve_joint_min_jerk
from planning.optimisation.min_jerk import default_intervals_per_segment
from planning.optimisation.joint_problem import JointFormulation
from planning.planners import plan
from planning.planners.problem import BoundaryState, JointPath, PlanProblem, RodLimits
from tests.planning.optimisation.helpers import (
    DIG,
    THREE,
    assert_within_limits,
    jerk_integral,
    quintic_jerk_integral,
)


def quintic_plan(machine, waypoints, **kwargs):
    return plan(PlanProblem(machine=machine, path=JointPath(np.asarray(waypoints)),
                            limits=RodLimits.of(machine), **kwargs), "quintic")


def quintic_spline_of(result, waypoints):
    knots = np.concatenate([[0.0], np.cumsum(result.diagnostics.segment_durations)])
    return QuinticSpline(knots, waypoints, 0, 0, 0, 0)


def test_rest_to_rest_without_active_limits_is_the_closed_form_quintic(machine):
    duration = 4.0
    result = solve_joint_min_jerk(machine, DIG, duration=duration)
    t = np.linspace(0.0, duration, 2001)
    exact = QuinticSpline([0.0, duration], DIG, 0, 0, 0, 0)
    assert np.abs(result.sample(t).q - exact(t)).max() < 1e-3
    assert np.abs(result.sample(t).qd - exact(t, 1)).max() < 2e-3
    assert result.peak_ratio < 0.5          # no limit anywhere near active
    # the continuous optimum is 720 |dq|^2 / T^5; constant jerk per interval can only be worse
    optimum = 720.0 * np.sum((DIG[1] - DIG[0]) ** 2) / duration**5
    assert optimum <= result.jerk_cost <= optimum * 1.02
    assert result.time_cost == 0.0 and result.time_weight == 0.0
    assert_within_limits(machine, result)


def test_at_the_quintic_planners_shortest_duration_min_jerk_has_less_jerk(machine):
    quintic = quintic_plan(machine, THREE)
    result = solve_joint_min_jerk(machine, THREE, duration=quintic.duration)
    assert result.duration == pytest.approx(quintic.duration, abs=1e-12)
    quintic_jerk = quintic_jerk_integral(quintic_spline_of(quintic, THREE))
    assert result.jerk_cost < quintic_jerk
    assert_within_limits(machine, result)


def test_two_waypoints_at_the_quintic_duration_cost_the_quintic_up_to_discretisation(machine):
    """With two waypoints the quintic is the continuous minimum-jerk plan itself: the optimiser,
    with constant jerk per interval, can only match it up to the discretisation."""
    quintic = quintic_plan(machine, DIG)
    result = solve_joint_min_jerk(machine, DIG, duration=quintic.duration)
    quintic_jerk = quintic_jerk_integral(quintic_spline_of(quintic, DIG))
    assert quintic_jerk <= result.jerk_cost <= 1.02 * quintic_jerk
    assert_within_limits(machine, result)


@pytest.mark.parametrize("waypoints", [DIG, THREE], ids=["two", "three"])
def test_free_time_finishes_and_reports_both_cost_terms(machine, waypoints):
    result = solve_joint_min_jerk(machine, waypoints)
    assert result.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert result.iterations > 0 and result.solve_time > 0
    assert result.time_weight == 1e4
    assert result.time_cost == pytest.approx(1e4 * result.duration)
    assert result.jerk_cost == pytest.approx(jerk_integral(result), rel=1e-9)
    assert result.cost == pytest.approx(result.jerk_cost + result.time_cost)
    # faster than the quintic planner, which keeps to one shape
    assert result.duration < quintic_plan(machine, waypoints).duration
    slower = solve_joint_min_jerk(machine, waypoints, time_weight=1e3)
    assert slower.duration > result.duration and slower.jerk_cost < result.jerk_cost
    assert_within_limits(machine, result)
    assert_within_limits(machine, slower)


@pytest.mark.parametrize("waypoints", [DIG, THREE], ids=["two", "three"])
def test_too_short_a_duration_names_a_shortest_that_is_then_feasible(machine, waypoints):
    quintic = quintic_plan(machine, waypoints).duration
    with pytest.raises(Infeasible) as info:
        solve_joint_min_jerk(machine, waypoints, duration=0.5 * quintic)
    shortest = info.value.limit
    assert info.value.field == "duration" and info.value.value == 0.5 * quintic
    assert f"the shortest feasible duration is {shortest:.4f} s" in info.value.message
    formulation = JointFormulation(machine, waypoints, BoundaryState(), RodLimits.of(machine), 24)
    assert formulation.duration_lower_bound() < shortest < quintic
    at_limit = solve_joint_min_jerk(machine, waypoints, duration=shortest)
    assert at_limit.duration == pytest.approx(shortest, abs=1e-12)
    assert_within_limits(machine, at_limit)
    with pytest.raises(Infeasible) as again:
        solve_joint_min_jerk(machine, waypoints, duration=0.99 * shortest)
    assert again.value.limit == shortest


def test_waypoints_and_boundary_states_are_met(machine):
    boundary = BoundaryState(start_velocity=np.array([0.05, 0.0, -0.05]),
                             end_acceleration=np.array([0.0, 0.02, 0.0]))
    for duration in (None, 3.0):
        result = solve_joint_min_jerk(machine, THREE, boundary=boundary, duration=duration)
        assert result.waypoint_times[0] == 0 and result.waypoint_times[-1] == result.duration
        assert np.all(np.diff(result.waypoint_times) > 0)
        samples = result.sample(result.waypoint_times)
        # exactly, to rounding: not to Ipopt's tolerance (the end velocity was 1e-9 to 2e-8 off)
        assert np.abs(samples.q - THREE).max() < 1e-12
        assert samples.qd[0] == pytest.approx(boundary.start_velocity, abs=1e-14)
        assert samples.qdd[0] == pytest.approx(boundary.start_acceleration, abs=1e-14)
        assert samples.qd[-1] == pytest.approx(boundary.end_velocity, abs=1e-12)
        assert samples.qdd[-1] == pytest.approx(boundary.end_acceleration, abs=1e-12)
        assert result.waypoint_error < 1e-12
        assert_within_limits(machine, result)


LIMIT_CASES = {
    "tight-acceleration": {"max_acceleration": [0.3, 0.25, 0.4]},
    "tight-speed": {"max_speed": [0.15, 0.2, 0.1]},
    "by-direction": {"max_extend_speed": [0.2, 0.5, 0.15], "max_retract_speed": [0.5, 0.1, 0.5]},
    "pump-flow": {"max_pump_flow": 2.0e-3},
    "four-waypoints": {},
}


LIMITS_BUDGET_S = 30.0
"""s: limits, not speed, are under test here; a loaded machine must not turn it into a budget test."""


@pytest.mark.parametrize("case", sorted(LIMIT_CASES))
def test_no_returned_plan_exceeds_a_rod_limit(machine, case):
    waypoints = THREE
    if case == "four-waypoints":
        waypoints = np.vstack([THREE, np.radians([[10.0, -70.0, -40.0]])])
    limits = RodLimits.of(machine, **LIMIT_CASES[case])
    for duration in (None, "shortest"):
        if duration == "shortest":
            with pytest.raises(Infeasible) as info:
                solve_joint_min_jerk(machine, waypoints, limits, duration=0.5,
                                     budget_s=LIMITS_BUDGET_S)
            duration = info.value.limit
        result = solve_joint_min_jerk(machine, waypoints, limits, duration=duration,
                                      budget_s=LIMITS_BUDGET_S)
        assert result.peak_ratio <= 1 - 1e-5
        assert_within_limits(machine, result)
        # at its shortest a plan is held by a limit
        if duration is not None:
            assert result.peak_ratio > 0.99


def test_a_tiny_budget_raises_budget_exceeded(machine):
    solve_joint_min_jerk(machine, THREE)            # built and warm: the budget is all solving
    with pytest.raises(BudgetExceeded) as info:
        solve_joint_min_jerk(machine, THREE, budget_s=1e-6)
    # the form planners.plan gives every method's: the seconds spent, the budget as limit
    assert info.value.field == "budget_s" and info.value.limit == 1e-6
    assert info.value.value >= 1e-6
    with pytest.raises(BudgetExceeded) as info:      # stopped by Ipopt's iteration callback
        solve_joint_min_jerk(machine, THREE, budget_s=2e-3)
    # the budget may run out before Ipopt's first iteration or after some: both say so
    assert "0.002 s time budget" in info.value.message


def test_the_solver_is_built_once_per_structure(machine):
    first = solve_joint_min_jerk(machine, DIG, duration=3.0, intervals_per_segment=11)
    again = solve_joint_min_jerk(machine, DIG[::-1], duration=2.0, intervals_per_segment=11)
    assert first.build_time > 0 and again.build_time == 0.0
    assert first.intervals == again.intervals == 11


def test_concurrent_calls_agree_with_sequential_ones(machine):
    durations = [2.5, 3.0, 3.5, 4.0]
    expected = [solve_joint_min_jerk(machine, THREE, duration=d, budget_s=LIMITS_BUDGET_S)
                .jerk_cost for d in durations]
    found, errors = [None] * len(durations), []

    def work(i):
        try:
            # four solvers built one after the other (CasADi's graphs under one lock) on a
            # loaded machine: a budget test it must not become
            found[i] = solve_joint_min_jerk(machine, THREE, duration=durations[i],
                                            budget_s=LIMITS_BUDGET_S).jerk_cost
        except Exception as error:  # noqa: BLE001 - reported below
            errors.append(error)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(len(durations))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert not errors
    assert found == pytest.approx(expected, rel=1e-9)


def test_sampling_is_exact_and_clipped(machine):
    result = solve_joint_min_jerk(machine, THREE, duration=3.0)
    knots = result.knots
    n = default_intervals_per_segment(2)
    assert knots[0] == 0 and knots[-1] == pytest.approx(3.0) and knots.size == 2 * n + 1
    # constant snap per interval: the jerk is linear inside an interval
    inside = knots[5] + np.array([0.1, 0.5, 0.9]) * (knots[6] - knots[5])
    jerk = result.sample(inside).qddd
    assert np.abs(jerk[1] - (jerk[0] + jerk[2]) / 2).max() <= 1e-9 * np.abs(jerk).max()
    assert np.abs(jerk[2] - jerk[0]).max() > 0
    # continuity of q, qd, qdd and the jerk across a knot
    eps = 1e-9
    around = result.sample(np.array([knots[7] - eps, knots[7] + eps]))
    for samples in around:
        assert np.abs(samples[1] - samples[0]).max() < 1e-6
    outside = result.sample(np.array([-1.0, 10.0]))
    assert np.allclose(outside.q, THREE[[0, -1]], atol=1e-9)
    assert result.sample(np.array([1.0])).q.shape == (1, 3)


def test_bad_input_is_named(machine):
    with pytest.raises(InvalidProblem) as info:
        solve_joint_min_jerk(machine, DIG[:1])
    assert info.value.field == "path.waypoints"
    with pytest.raises(InvalidProblem) as info:
        solve_joint_min_jerk(machine, [DIG[0], DIG[0], DIG[1]])
    assert info.value.field == "path.waypoints.1"
    with pytest.raises(Unreachable) as info:
        solve_joint_min_jerk(machine, [[0, -1.5, -1.0], [0, -1.5, 2.0]])
    assert info.value.field == "path.waypoints.1.2"
    for name, kwargs in (("duration", {"duration": -1.0}), ("time_weight", {"time_weight": 0}),
                         ("budget_s", {"budget_s": float("nan")}),
                         ("intervals_per_segment", {"intervals_per_segment": 2})):
        with pytest.raises(InvalidProblem) as info:
            solve_joint_min_jerk(machine, DIG, **kwargs)
        assert info.value.field == name
    with pytest.raises(Infeasible) as info:
        solve_joint_min_jerk(machine, DIG, boundary=BoundaryState(
            start_velocity=np.array([0.0, 2.0, 0.0])))
    assert info.value.field == "start_velocity.stick"


@pytest.mark.parametrize("joint, side, waypoints", [
    (1, 1, [[0.547274917373207, -2.336761269524417, 0.5801246170596368],
            [0.051650207151882066, np.nan, 0.6006847807574975],
            [0.4079545265508795, -0.982083945370114, -2.437944824928262]]),
    (2, 1, [[-0.5579601656441114, -0.9537751557107603, 0.5606342131119595],
            [-1.1240568050666417, -2.5499528311052226, np.nan],
            [-0.22758197672758906, -1.778194654579864, -0.5166488903924331]]),
])
def test_a_waypoint_a_quarter_milliradian_inside_a_range_plans(machine, joint, side, waypoints):
    # found by random search: with ranges at the knots only, the plan through the middle
    # waypoint (nan: 0.25 mrad inside the range's end) overshot the range between knots by up to
    # 0.8 mrad and no tightening repaired it
    waypoints = np.array(waypoints)
    waypoints[1, joint] = machine.joint_limits[joint, side] + (2.5e-4 if side == 0 else -2.5e-4)
    result = solve_joint_min_jerk(machine, waypoints)
    assert_within_limits(machine, result)
    assert result.sample(result.waypoint_times).q == pytest.approx(waypoints, abs=1e-8)


@pytest.mark.parametrize("move", [1e-9, 1e-6, 1e-4])
def test_a_tiny_move_takes_the_time_its_jerk_asks_for(machine, move):
    """With no limit binding, the least 720 d^2 / T^5 + w T of the rest-to-rest quintic (the
    exact minimum-jerk motion) is at T = (3600 d^2 / w)^(1/6), no less than the library's 1 ms:
    0.84 ms for a 1e-9 rad move (which took 2.5 s, Ipopt stopping on a flat objective), 8.4 ms
    for 1e-6, 39 ms for 1e-4."""
    from planning.planners.problem import MIN_DURATION

    start = DIG[0]
    end = start + np.array([move, 0.0, 0.0])
    result = solve_joint_min_jerk(machine, np.stack([start, end]))
    weight = result.time_weight
    best = max((3600.0 * move**2 / weight) ** (1 / 6), MIN_DURATION)
    assert result.duration == pytest.approx(best, rel=2e-3), (result.duration, best)
    assert result.duration >= MIN_DURATION * (1 - 1e-12)
