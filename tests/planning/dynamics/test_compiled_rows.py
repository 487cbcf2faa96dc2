"""The dense load check's fused needs (``constraints.dynamic_needs``: the dynamic limits' largest
stretch need per point, without building their rows) against the rows themselves
(``rows_at``, ``stretch_needs``), which the oracles of ``test_time_optimal_with_load.py`` and
``test_outlet_pressure.py`` hold to Pinocchio's RNEA and the plant's chamber flows; and a need
over a bound that is not positive, which no speed meets."""

import numpy as np
import pytest

from planning.constraints import (PathPoints, Rows, dynamic_needs, load_limits, path_forces,
                                  rows_at, stretch_needs)
from planning.dynamics.load import Load
from planning.planners.path_following import full_coefficients
from planning.planners.problem import CartesianPath, PlanProblem, RodLimits
from planning.planners.time_optimal import checked_paths
from planning.simulation.soil import SOILS
from tests.planning.test_paths import DIGGING, LEVELLING


@pytest.mark.parametrize("tip_path", [DIGGING, LEVELLING], ids=["digging", "levelling"])
@pytest.mark.parametrize("payload, soil", [(0.0, None), (450.0, None), (200.0, "I"),
                                           (0.0, "II")])
@pytest.mark.parametrize("at_speed_limit", [False, True])
def test_dense_needs_are_those_of_the_rows(machine, tip_path, payload, soil, at_speed_limit):
    load = Load(payload, None if soil is None else SOILS[soil])
    problem = PlanProblem(machine, CartesianPath((tip_path,)), RodLimits.of(machine), load=load)
    path = checked_paths(problem)[0][0]
    s = np.linspace(0.0, 1.0, 2001)
    c1, c2 = full_coefficients(machine, path).at(s)
    points = PathPoints(c1, c2, path_forces(machine, path, load, s),
                        tangent_at_speed_limit=at_speed_limit)
    rng = np.random.default_rng(7)
    u, x = rng.normal(scale=2.0, size=s.size), rng.uniform(0.0, 2.0, size=s.size)
    limits = load_limits(problem)
    need, feasible = dynamic_needs(limits, points, u, x)
    rows = rows_at(limits, points)
    assert np.array_equal(need, stretch_needs(rows, u, x).max(axis=1, initial=0.0))
    assert feasible == (not np.any(rows.bound < 0))
    assert need.max() > 0.0


def test_a_need_over_a_bound_that_is_not_positive_is_infinite():
    # a u + b x = 2 > 0 against bounds 1, 0, -1; and a row the motion does not press (-1 <= 0)
    rows = Rows(np.array([[1.0, 1.0, 1.0, -1.0]]), np.array([[1.0, 1.0, 1.0, 0.0]]),
                np.array([[1.0, 0.0, -1.0, -1.0]]), ("a", "b", "c", "d"))
    need = stretch_needs(rows, np.array([1.0]), np.array([1.0]))
    assert need.tolist() == [[2.0, np.inf, np.inf, 0.0]]
