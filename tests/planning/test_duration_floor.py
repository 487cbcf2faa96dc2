"""Limits too tight for any plan of at most an hour are refused before any optimisation, by every
method, naming ``limits``; the floor counts the pump flow as it counts the rod speeds (F18)."""

import tomllib
from pathlib import Path

import numpy as np
import pytest

from planning.errors import Infeasible
from planning.paths.tip_paths import LinePath
from planning.planners import plan
from planning.planners.problem import CartesianPath, PlanProblem, RodLimits
from tests import oracles

TOML = Path(__file__).resolve().parents[2] / "planning" / "models" / "boreks2201.toml"
LEVEL = LinePath((3.4, -1.1), (1.4, -1.1), (-2.4435, -2.4435))


def _pump_floor(machine, start, end, flow: float) -> float:
    """sum A |dL| / Q between two tip poses: the oracles' inverse kinematics and geometry, the
    areas from the machine file's bores and rods (the flow the rods draw is sum A |L'|)."""
    cylinders = tomllib.loads(TOML.read_text())["cylinders"]
    lengths = oracles.cylinder_lengths(machine, np.stack([
        oracles.tip_inverse(machine, x, y, psi) for x, y, psi in (start, end)]))
    travel = lengths[1] - lengths[0]
    area = [np.pi / 4 * (c["bore_m"]**2 - (0.0 if d >= 0 else c["rod_m"]**2))
            for c, d in zip((cylinders[n] for n in ("boom", "stick", "bucket")), travel)]
    return float(np.dot(area, np.abs(travel))) / flow


@pytest.mark.parametrize("method", ["min_jerk", "jerk_limited"])
def test_a_pump_flow_no_plan_of_an_hour_can_keep_is_refused_at_once(machine, method):
    flow = 1e-6
    problem = PlanProblem(machine, CartesianPath((LEVEL,), "levelling"),
                          RodLimits.of(machine, max_pump_flow=flow), sample_time=0.5)
    with pytest.raises(Infeasible) as refused:     # not SolverFailed, nor BudgetExceeded
        plan(problem, method)
    floor = _pump_floor(machine, (3.4, -1.1, -2.4435), (1.4, -1.1, -2.4435), flow)
    assert floor > 3600
    assert refused.value.field == "limits" and refused.value.limit == 3600
    assert refused.value.value == pytest.approx(floor, rel=1e-6)


# jerk_limited plans this body well within 0.3 s (a 6909 s plan, refused naming ``limits``):
# a budget its solve cannot meet
@pytest.mark.parametrize("method, budget", [("min_jerk", 0.3), ("jerk_limited", 0.005)])
def test_a_plan_out_of_budget_names_the_time_spent_and_the_budget(machine, method, budget):
    """One form for every method (F20): ``value`` the seconds spent, ``limit`` the budget."""
    from planning.errors import BudgetExceeded
    from planning.planners.problem import JointPath

    waypoints = np.array([[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491]])
    problem = PlanProblem(machine, JointPath(waypoints),
                          RodLimits.of(machine, max_pump_flow=1e-6), budget_s=budget)
    with pytest.raises(BudgetExceeded) as out:
        plan(problem, method)
    error = out.value
    assert error.field == "budget_s" and error.limit == budget
    assert error.value >= error.limit * 0.99, (error.value, error.limit)
