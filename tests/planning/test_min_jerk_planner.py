"""The min_jerk planner (CasADi + Ipopt) behind the common interface, against the other methods."""

import dataclasses

import numpy as np
import pytest

from planning.errors import InvalidProblem
from planning.paths.tip_paths import SplinePath
from planning.planners import plan
from planning.planners.problem import CartesianPath, JointPath, PlanProblem, RodLimits
from tests.plan_checks import assert_valid_plan
from tests.planning.test_paths import DIGGING, LEVELLING

PATHS = [CartesianPath((DIGGING,)), CartesianPath((LEVELLING,)),
         JointPath(np.radians([[0, -90, -60], [20, -60, -20]]))]


def squared_jerk(result) -> float:
    """The integral of the summed squared joint jerk, from the samples (trapezoid rule)."""
    return float(np.trapezoid(np.sum(result.joints.qddd**2, axis=1), result.joints.t))


@pytest.mark.parametrize("path", PATHS, ids=["digging", "levelling", "joint"])
def test_min_jerk_plans_are_valid_and_no_faster_than_toppra(machine, path):
    problem = PlanProblem(machine, path, RodLimits.of(machine), sample_time=0.01)
    free = plan(problem, "min_jerk")
    assert free.diagnostics.solver[0].status == "Solve_Succeeded"
    assert free.diagnostics.time_cost > 0 and free.diagnostics.jerk_cost > 0
    # sampled every 2 ms for the finite-difference checks: a C3 time law's snap is largest in its
    # first and last intervals, where 10 ms samples differentiate qd to only 0.4 %
    fixed = dataclasses.replace(problem, duration=free.duration, sample_time=0.002)
    assert_valid_plan(fixed, plan(fixed, "min_jerk"), "min_jerk")
    assert plan(problem, "toppra").duration <= free.duration * (1 + 1e-9)
    if isinstance(path, CartesianPath):
        assert free.diagnostics.max_path_error < 1e-8


@pytest.mark.parametrize("path", PATHS[:2], ids=["digging", "levelling"])
def test_min_jerk_has_less_jerk_than_the_quintic_in_the_quintics_time(machine, path):
    problem = PlanProblem(machine, path, RodLimits.of(machine), sample_time=0.002)
    quintic = plan(problem, "quintic")
    smooth = plan(dataclasses.replace(problem, duration=quintic.duration), "min_jerk")
    assert smooth.duration == pytest.approx(quintic.duration)
    assert squared_jerk(smooth) <= squared_jerk(quintic) * 1.01


def test_min_jerk_refuses_spline_tip_paths(machine):
    spline = SplinePath(np.array([[3.5, -1.1, -2.4], [2.5, -1.4, -2.6], [1.5, -1.1, -2.9]]),
                        machine.segment_lengths[2])
    with pytest.raises(InvalidProblem) as info:
        plan(PlanProblem(machine, CartesianPath((spline,)), RodLimits.of(machine)), "min_jerk")
    assert info.value.field == "path.interpolation"


def test_limits_too_tight_for_any_plan_are_refused_before_optimising(machine):
    from planning.errors import Infeasible

    limits = RodLimits.of(machine, max_speed=[1e-6] * 3)
    with pytest.raises(Infeasible) as info:
        plan(PlanProblem(machine, PATHS[0], limits), "min_jerk")
    assert info.value.field == "limits" and info.value.value > 3600


def test_a_guess_outside_the_ranges_still_plans(machine):
    """The quintic through these waypoints, min_jerk's initial guess, swings 0.3 rad past the
    stick's range (the quintic planner refuses them), where the bucket's four-bar does not
    close: every rod row was NaN and Ipopt stopped at once (``SolverFailed``), though LSPB and
    TOPP-RA plan the same waypoints. The guess is kept inside the ranges."""
    from planning.errors import Unreachable

    waypoints = np.array([[0.431, -1.461, -1.05], [0.417, -1.34, -1.117], [0.18, -0.757, 0.244],
                          [0.171, -1.904, 0.131], [0.334, -2.101, -0.202]])
    # a budget a loaded machine's first build of a five-waypoint solver does not exhaust
    problem = PlanProblem(machine, JointPath(waypoints), RodLimits.of(machine), sample_time=0.002,
                          budget_s=60.0)
    with pytest.raises(Unreachable):
        plan(problem, "quintic")
    result = plan(problem, "min_jerk")
    assert_valid_plan(problem, result, "min_jerk")
    assert np.abs(result.joints.q[[0, -1]] - waypoints[[0, -1]]).max() < 1e-9


def test_every_solve_of_a_plan_shares_its_budget(machine):
    """A Cartesian path of three segments with a duration takes six solves (each segment free,
    then each at its share of the duration): given a third of the whole plan's time as its
    budget, the plan runs out of it (each solve used to get the whole budget afresh, so the plan
    finished past it)."""
    import time

    from planning.errors import BudgetExceeded
    from planning.paths.tip_paths import LinePath

    corners = [(3.5, -1.1), (2.8, -1.1), (2.1, -1.1), (1.4, -1.1)]
    segments = tuple(LinePath(a, b, (-2.4435, -2.4435)) for a, b in zip(corners, corners[1:]))
    problem = PlanProblem(machine, CartesianPath(segments), RodLimits.of(machine), duration=4.0,
                          sample_time=0.05)
    times = []
    for _ in range(3):      # warm: the solver is built once, then the fastest of the runs
        start = time.perf_counter()
        plan(problem, "min_jerk")
        times.append(time.perf_counter() - start)
    budget = min(times) / 3
    with pytest.raises(BudgetExceeded) as info:
        plan(dataclasses.replace(problem, budget_s=budget), "min_jerk")
    assert info.value.field == "budget_s"


@pytest.mark.parametrize("path", PATHS + ["range to range"],
                         ids=["digging", "levelling", "joint", "range to range"])
def test_the_returned_plan_ends_at_rest_and_within_the_ranges_exactly(machine, path):
    """The samples end at rest to rounding (they came back 1e-9 to 2e-8 rad/s off: the motion
    integrated from its start met its end only to Ipopt's tolerance) and stay within the
    joint ranges to rounding at every sample, from every range's lower end to its upper."""
    if path == "range to range":
        path = JointPath(machine.joint_limits.T.copy())
    problem = PlanProblem(machine, path, RodLimits.of(machine), sample_time=1e-3)
    result = plan(problem, "min_jerk")
    assert np.abs(result.joints.qd[[0, -1]]).max() < 1e-12
    assert np.abs(result.joints.qdd[[0, -1]]).max() < 1e-12
    low, high = machine.joint_limits[:, 0], machine.joint_limits[:, 1]
    assert np.all(result.joints.q >= low - 1e-12) and np.all(result.joints.q <= high + 1e-12)
