"""min_jerk and jerk_limited plan against the dynamic limits (cylinder force, valve capacity) as
rows of their NLPs, not by stretching a kinematic plan afterwards.

Oracle, written here: the required rod force of the returned motion from Pinocchio's RNEA on
``models/boreks2201.urdf`` (payload as Pinocchio's point inertia), the soil by the simulator's
scalar law at the tooth velocity from Pinocchio's frame Jacobian, the simulator's seal friction,
mapped to the rods by dL/dtheta from five-point differences of the vector-geometry cylinder
lengths (``tests/oracles.py``); the limits from the simulator's hydraulic parameters and valve
functions. The returned motion is sampled 20 times denser than the plan's samples.
"""

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from planning.constraints import FORCE_MARGIN, VALVE_MARGIN
from planning.dynamics.load import Load
from planning.paths.tip_paths import ParabolaPath
from planning.planners import plan
from planning.planners.problem import CartesianPath, JointPath, PlanProblem, RodLimits
from planning.simulation.hydraulics import (HydraulicParameters, inlet_speed_squared,
                                            machine_cylinders, open_valve_speed_squared)
from planning.simulation.soil import SOILS, tooth_force
from tests import oracles
from tests.planning.dynamics.urdf_model import urdf_model

DIGGING = ParabolaPath((3.6, -1.1), (1.6, -1.1), 0.5, (-1.9198621771937625, -np.pi))
SHALLOW = ParabolaPath((3.8, -1.1), (1.8, -1.1), 0.3, (-1.9198621771937625, -np.pi))
CASES = {"paper-digging, 200 kg, soil I": (CartesianPath((DIGGING,), "digging"),
                                          Load(200.0, SOILS["I"])),
         "0.3 m cut, 200 kg, soil I": (CartesianPath((SHALLOW,), "digging"),
                                       Load(200.0, SOILS["I"])),
         "joint move, 450 kg": (JointPath(np.array([[0.0, -1.5708, -1.0472],
                                                    [0.3491, -1.0472, -0.3491]])), Load(450.0))}
RELATIVE = 1e-9


def rod_levers(machine, q, step=1e-4):
    """(N, 3) dL_j/dtheta_j by five-point differences of the vector-geometry lengths."""
    out = np.zeros_like(q)
    for j in range(3):
        e = np.zeros(3)
        e[j] = step
        lengths = [oracles.cylinder_lengths(machine, q + k * e)[:, j] for k in (-2, -1, 1, 2)]
        out[:, j] = (lengths[0] - 8 * lengths[1] + 8 * lengths[2] - lengths[3]) / (12 * step)
    return out


def oracle_forces(machine, load, q, qd, qdd):
    """(N, 3) required rod forces (N, + extends) of a sampled motion: rigid bodies, payload,
    soil and seal friction."""
    model = urdf_model(machine, load.payload_kg)
    data = model.createData()
    frame = model.getFrameId("tip")
    lever = rod_levers(machine, q)
    velocity = lever * qd
    params = HydraulicParameters.from_machine(machine)
    force = np.zeros_like(q)
    for k in range(q.shape[0]):
        torque = pin.rnea(model, data, q[k], qd[k], qdd[k])
        if load.soil is not None:
            jacobian = pin.computeFrameJacobian(model, data, q[k], frame,
                                                pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:2]
            tip = data.oMf[frame].translation
            v = jacobian @ qd[k]
            f = np.array(tooth_force(load.soil.specific_cutting_resistance_pa
                                     * machine.extras["bucket_width_m"], load.soil.normal_ratio,
                                     -machine.o1_height, tip[1], v[0], v[1]))
            torque = torque - jacobian.T @ f
        force[k] = torque / lever[k]
    for j, cyl in enumerate(machine_cylinders(machine)):
        v = velocity[:, j]
        force[:, j] += (cyl.coulomb * np.tanh(v / params.friction_smoothing_speed_mps)
                        + cyl.viscous * v)
    return force


def oracle_ratios(machine, load, q, qd, qdd):
    """(force ratio, valve ratio) (N, 3) of a sampled motion: required force over what the
    limit allows in its direction, and rod speed over VALVE_MARGIN x the open valve's speed."""
    velocity = rod_levers(machine, q) * qd
    force = oracle_forces(machine, load, q, qd, qdd)
    params = HydraulicParameters.from_machine(machine)
    force_ratio, valve_ratio = np.zeros_like(q), np.zeros_like(q)
    for j, cyl in enumerate(machine_cylinders(machine)):
        v = velocity[:, j]
        f = force[:, j]
        extend = FORCE_MARGIN * params.relief_pressure_pa * cyl.piston_area
        retract = FORCE_MARGIN * params.relief_pressure_pa * cyl.annulus_area
        force_ratio[:, j] = np.where(f >= 0, f / extend, -f / retract)
        out = v >= 0
        open2 = np.where(out, open_valve_speed_squared(cyl, params, f, True),
                         open_valve_speed_squared(cyl, params, f, False))
        inlet = np.where(out, inlet_speed_squared(cyl, params, True),
                         inlet_speed_squared(cyl, params, False))
        allowed = VALVE_MARGIN * np.sqrt(np.maximum(np.minimum(open2, inlet), 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            valve_ratio[:, j] = np.where(np.abs(v) > 0, np.abs(v) / allowed, 0.0)
    return force_ratio, valve_ratio


def old_stretched_duration(problem, method) -> float:
    """What main returned before the rows: the kinematic plan (``dynamic_limits`` off) slowed
    down uniformly by the least factor k that brings it within the dynamic limits (rates / k,
    accelerations / k^2), k found here by bisection on the oracle."""
    free = plan(dataclasses.replace(problem, dynamic_limits=False), method)
    j = free.joints

    def within(k):
        force, valve = oracle_ratios(problem.machine, problem.load, j.q, j.qd / k, j.qdd / k**2)
        return max(force.max(), valve.max()) <= 1.0

    low, high = 1.0, 4.0
    assert not within(low) and within(high)
    for _ in range(30):
        middle = 0.5 * (low + high)
        low, high = (low, middle) if within(middle) else (middle, high)
    return free.duration * high


@pytest.mark.parametrize("method", ["min_jerk", "jerk_limited"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_plans_keep_the_dynamic_limits_by_an_independent_oracle(machine, method, case):
    path, load = CASES[case]
    # limits, not speed, are under test: a loaded machine must not make it a budget test
    problem = PlanProblem(machine, path, RodLimits.of(machine), load=load, budget_s=60.0)
    result = plan(problem, method)
    dense = plan(dataclasses.replace(problem, sample_time=problem.sample_time / 20,
                                     max_samples=10**7), method)
    assert dense.duration == result.duration        # the same plan, sampled densely
    j = dense.joints
    force, valve = oracle_ratios(machine, load, j.q, j.qd, j.qdd)
    assert force.max() <= 1 + RELATIVE, force.max(axis=0)
    assert valve.max() <= 1 + RELATIVE, valve.max(axis=0)
    # a dynamic limit binds (the plan is at it somewhere), and planning against it beats
    # slowing the kinematic plan down to it
    assert max(force.max(), valve.max()) >= 0.99, (force.max(axis=0), valve.max(axis=0))
    old = old_stretched_duration(problem, method)
    assert result.duration <= 0.9 * old, (result.duration, old)
