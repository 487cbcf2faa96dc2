"""The ideal force actuator driven by the planned forces reproduces the plan (issue 14's test)."""

import numpy as np
import pytest

from application.convert import plan_problem
from application.schemas.plan import PlanRequest
from application.settings import ApplicationSettings
from planning.dynamics.load import Load
from planning.planners import plan
from planning.simulation import simulate
from planning.simulation.soil import SOILS
from tests import oracles
from tests.planning.optimisation.test_load_rows import oracle_forces


@pytest.mark.parametrize("payload, soil", [(450.0, None), (200.0, "I"), (0.0, None)])
def test_the_force_actuator_driven_by_the_planned_forces_reproduces_the_plan(machine, payload,
                                                                            soil):
    """``paper-digging`` planned for its load and run, without feedback, on the ideal force
    actuator with that load, seal friction on: the forces it applies are the plan's required
    forces by Pinocchio's RNEA on the URDF, the soil law at Pinocchio's tooth velocity and the
    seal friction (``oracle_forces``, at each hold interval's middle, where the actuator holds
    them), to 0.2 % of the largest, and the rods follow the plan to 20 micrometres, the tooth
    (the tests' own geometry) to 0.1 mm. With 450 kg it diverged (a 422 at 0.26 s): its
    velocity loop took only the diagonal of the rod-space inertia, and a full bucket couples the
    joints so that the loop's discrete pole sat at -1.8; and without friction in its forces the
    empty bucket missed by 53 / 99 mm."""
    load = Load(payload, SOILS[soil] if soil else None)
    request = PlanRequest.model_validate({"scenario": "paper-digging"})
    planned = plan(plan_problem(request, machine, ApplicationSettings(), load), "quintic")
    result = simulate(machine, planned.joints, controller="none", actuator="force",
                      payload_kg=payload, soil=soil)
    ts = result.summary.sample_time_s
    inside = result.t + ts <= planned.duration
    middle = result.t[inside] + 0.5 * ts
    q, qd, qdd = planned.joints.motion.at(middle)[:3]
    required = oracle_forces(machine, load, q, qd, qdd)
    applied = result.cylinders.force[inside]
    assert np.abs(applied - required).max() <= 2e-3 * np.abs(required).max()
    assert result.summary.max_abs_error.max() < 2e-5
    tip_planned = oracles.world_pins(machine, result.joints.desired)["tip"]
    tip_simulated = oracles.world_pins(machine, result.joints.actual)["tip"]
    assert np.abs(tip_planned - tip_simulated).max() < 1e-4
