"""The controller's load compensation against the simulated plant: a soil stronger than planned
tracked much closer than by the PID alone, the planned load tracked as well as without it, a
hold that stays still, and what it refuses.

The reference is the plant (Pinocchio rigid bodies, the valve and chamber model): the tracking
errors are measured on it, with and without the compensation, for the same plan."""

import dataclasses

import numpy as np
import pytest

from planning.dynamics.load import Load
from planning.errors import InvalidProblem
from planning.paths.tip_paths import ParabolaPath
from planning.planners import plan
from planning.planners.problem import CartesianPath, PlanProblem, RodLimits
from planning.simulation import simulate
from planning.simulation.controller import TUNED, Controller
from planning.simulation.soil import SOILS

SHALLOW = ParabolaPath((3.8, -1.1), (1.8, -1.1), 0.3, (-1.9198621771937625, -np.pi))
COMPENSATED = Controller("pid", TUNED, load_compensation=True)


def _tip_error(run) -> float:
    return max(run.summary.tip_max_abs_error_x, run.summary.tip_max_abs_error_y)


@pytest.fixture(scope="module")
def cut(machine):
    """The 0.3 m cut planned for soil I and 200 kg (quintic), and the soil 30 % stronger."""
    soil = SOILS["I"]
    problem = PlanProblem(machine, CartesianPath((SHALLOW,), "digging"), RodLimits.of(machine),
                          load=Load(200.0, soil))
    stronger = dataclasses.replace(
        soil, specific_cutting_resistance_pa=1.3 * soil.specific_cutting_resistance_pa)
    return plan(problem, "quintic"), soil, stronger


def test_a_soil_stronger_than_planned_is_tracked_closer(machine, cut):
    result, soil, stronger = cut
    runs = {controller.load_compensation: simulate(
        machine, result.joints, controller=controller, payload_kg=200.0, soil=stronger,
        planned_soil=soil) for controller in (Controller("pid", TUNED), COMPENSATED)}
    alone, compensated = _tip_error(runs[False]), _tip_error(runs[True])
    assert alone > 0.015                    # the PID alone lags the unplanned force
    assert compensated <= 0.5 * alone and compensated <= 0.010, (alone, compensated)
    summary = runs[True].summary
    assert not summary.valve_saturated.any() and not summary.relief_opened.any()
    assert summary.controller == "pid:tuned+load_compensation"


def test_the_planned_load_is_tracked_as_well_as_without_it(machine, cut):
    result, soil, _ = cut
    alone, compensated = (_tip_error(simulate(machine, result.joints, controller=c,
                                              payload_kg=200.0, soil=soil))
                          for c in (Controller("pid", TUNED), COMPENSATED))
    assert compensated <= 0.010 and compensated <= alone + 0.001, (alone, compensated)


def test_a_heavier_bucket_than_planned_is_tracked_closer_and_settles(machine, short_move):
    """The README's move, planned empty and run with 200 kg in the bucket, then held 2 s: the
    compensation reads the whole unplanned load, tracks it several times closer than the PID
    alone (whose slow boom integrator still leaves millimetres at the end) and settles still."""
    alone, compensated = (simulate(machine, short_move.joints, controller=c, payload_kg=200.0,
                                   planned_payload_kg=0.0, hold_time=2.0)
                          for c in (Controller("pid", TUNED), COMPENSATED))
    assert _tip_error(compensated) <= 0.3 * _tip_error(alone), (_tip_error(alone),
                                                                 _tip_error(compensated))
    assert not compensated.summary.relief_opened.any()
    assert not compensated.summary.valve_saturated.any()
    last = compensated.t >= compensated.t[-1] - 0.5       # the last 0.5 s of the hold
    assert np.abs(compensated.cylinders.error[last]).max() < 1e-3


def test_force_actuator_refuses_it(machine, short_move):
    with pytest.raises(InvalidProblem) as error:
        simulate(machine, short_move.joints, controller=COMPENSATED, actuator="force")
    assert error.value.field == "controller.load_compensation"
