"""Minimum jerk along a geometric path: against the quintic, the joint-space optimum, the limits."""

import casadi as ca
import numpy as np
import pytest

from planning.errors import Infeasible, InvalidProblem, Unreachable
from planning.interpolation.quintic import QuinticSpline
from planning.optimisation import solve_joint_min_jerk, solve_path_min_jerk
from planning.planners.problem import RodLimits
from tests.planning.optimisation.helpers import DIG, assert_within_limits, jerk_integral

BULGE = np.array([0.15, -0.10, 0.20])


def line(s):
    """Straight line in joint space from DIG[0] to DIG[1]."""
    return ca.vertcat(*[DIG[0, j] + (DIG[1, j] - DIG[0, j]) * s for j in range(3)])


def curve(s):
    """The same ends, bulging sideways by BULGE (rad) at s = 1/2."""
    return ca.vertcat(*[DIG[0, j] + (DIG[1, j] - DIG[0, j]) * s + BULGE[j] * ca.sin(np.pi * s)
                        for j in range(3)])


def family(s, p):
    """Straight lines from p[0:3] to p[3:6]."""
    return ca.vertcat(*[p[j] + (p[3 + j] - p[j]) * s for j in range(3)])


def curve_numeric(s):
    s = np.asarray(s)[:, None]
    return DIG[0] + (DIG[1] - DIG[0]) * s + BULGE * np.sin(np.pi * s)


def test_a_straight_line_at_rest_to_rest_is_the_closed_form_quintic(machine):
    duration = 4.0
    result = solve_path_min_jerk(machine, line, duration=duration)
    t = np.linspace(0.0, duration, 2001)
    exact = QuinticSpline([0.0, duration], DIG, 0, 0, 0, 0)
    assert np.abs(result.sample(t).q - exact(t)).max() < 1e-3
    optimum = 720.0 * np.sum((DIG[1] - DIG[0]) ** 2) / duration**5
    assert optimum <= result.jerk_cost <= 1.02 * optimum
    assert_within_limits(machine, result)


def test_the_joint_space_optimum_is_no_worse_than_any_path(machine):
    along = solve_path_min_jerk(machine, line)
    free = solve_joint_min_jerk(machine, DIG)
    assert free.cost <= along.cost * 1.01        # different discretisations: 1 %
    assert along.time_cost == pytest.approx(1e4 * along.duration)
    assert along.jerk_cost == pytest.approx(jerk_integral(along), rel=1e-6)
    assert_within_limits(machine, along)


@pytest.mark.parametrize("duration", [None, 3.0], ids=["free", "given"])
def test_a_curved_path_is_followed_forward_within_the_limits(machine, duration):
    result = solve_path_min_jerk(machine, curve, duration=duration)
    assert_within_limits(machine, result)
    law = result.motion.time_law
    t = np.linspace(0.0, result.duration, 4001)
    s, sd = (column[:, 0] for column in law.evaluate(t)[:2])
    assert np.all(sd >= -1e-9 * sd.max()) and np.all(np.diff(s) >= -1e-12)
    assert np.abs(result.sample(t).q - curve_numeric(s)).max() < 1e-12
    ends = result.sample(np.array([0.0, result.duration]))
    # the time law is integrated exactly from rest: it meets s = 1 to the solver's residuals
    assert np.abs(ends.q - curve_numeric(np.array([0.0, 1.0]))).max() < 1e-8
    assert np.abs(ends.qd).max() < 1e-8 and np.abs(ends.qdd).max() < 1e-7
    assert result.waypoint_error < 1e-8


LIMITS_BUDGET_S = 30.0
"""s: limits, not speed, are under test here; a loaded machine must not turn it into a budget test."""


def test_a_path_too_short_names_a_shortest_that_is_then_feasible(machine):
    limits = RodLimits.of(machine, max_speed=[0.3, 0.3, 0.3])
    with pytest.raises(Infeasible) as info:
        solve_path_min_jerk(machine, curve, limits, duration=0.3, budget_s=LIMITS_BUDGET_S)
    shortest = info.value.limit
    assert info.value.field == "duration" and f"{shortest:.4f} s" in info.value.message
    result = solve_path_min_jerk(machine, curve, limits, duration=shortest,
                                 budget_s=LIMITS_BUDGET_S)
    assert result.duration == pytest.approx(shortest, abs=1e-12)
    assert result.peak_ratio > 0.99
    assert_within_limits(machine, result)


def test_a_path_family_reuses_its_solver_and_matches_a_plain_path(machine):
    first = solve_path_min_jerk(machine, family, parameters=DIG.ravel(), duration=2.5,
                                intervals=20)
    other = solve_path_min_jerk(machine, family, parameters=DIG[::-1].ravel(), duration=2.5,
                                intervals=20)
    plain = solve_path_min_jerk(machine, line, duration=2.5, intervals=20)
    assert other.build_time == 0.0
    t = np.linspace(0.0, 2.5, 501)
    assert np.abs(first.sample(t).q - plain.sample(t).q).max() < 1e-8
    assert np.abs(other.sample(t).q - plain.sample(2.5 - t).q).max() < 1e-5   # reversed line
    assert np.abs(first.sample(t).q[[0, -1]] - DIG).max() < 1e-9


def test_bad_paths_are_named(machine):
    with pytest.raises(Unreachable) as info:
        solve_path_min_jerk(machine, lambda s: ca.vertcat(0.0, -1.5, -1.0 + 4.0 * s))
    assert info.value.field == "path" and "bucket joint range" in info.value.message
    with pytest.raises(InvalidProblem):
        solve_path_min_jerk(machine, lambda s: ca.vertcat(0.0, -1.5, -1.0 + 0.0 * s))
    with pytest.raises(InvalidProblem) as info:
        solve_path_min_jerk(machine, "not a path")
    assert info.value.field == "path"
