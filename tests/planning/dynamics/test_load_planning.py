"""Plans made for a load: the forces they report against independent oracles (the simulator's
hydraulic plant holding still, Pinocchio's energies on the URDF, the simulator's soil law), and
every plan's forces and valve ratios within their limits on a grid denser than its samples."""

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from planning.constraints import FORCE_MARGIN, VALVE_MARGIN, ForcePeaks, rod_motion
from planning.dynamics.load import Load
from planning.errors import Infeasible, InvalidProblem
from planning.kinematics.tip import joints_for_tip
from planning.paths.tip_paths import ParabolaPath
from planning.planners import plan
from planning.planners.problem import (BoundaryState, CartesianPath, JointPath, PlanProblem,
                                       RodLimits)
from planning.simulation.closed_loop import simulate
from planning.simulation.hydraulics import machine_cylinders
from planning.simulation.soil import SOILS, tooth_force
from planning.trajectory import JointTrajectory
from tests.plan_checks import assert_valid_plan
from tests.planning.dynamics.urdf_model import urdf_model

DIGGING = ParabolaPath((3.6, -1.1), (1.6, -1.1), 0.5, (-1.9198621771937625, -np.pi))
SHALLOW = ParabolaPath((3.8, -1.1), (1.8, -1.1), 0.3, (-1.9198621771937625, -np.pi))



@pytest.mark.parametrize("payload", [0.0, 450.0])
def test_required_hold_force_matches_the_simulated_hydraulic_hold(machine, payload):
    q = joints_for_tip(machine, np.array([[3.0, -0.8, np.radians(-120)]]))[0]
    t = np.array([0.0, 0.5])
    still = JointTrajectory(t, np.tile(q, (2, 1)), np.zeros((2, 3)), np.zeros((2, 3)),
                            np.zeros((2, 3)))
    result = simulate(machine, still, payload_kg=payload, hold_time=4.0)
    held = result.cylinders.force[-1]      # net hydraulic force A_A p_A - A_B p_B, settled
    ours = rod_motion(machine, Load(payload), q[None], np.zeros((1, 3)),
                      np.zeros((1, 3))).force[0]
    assert np.allclose(ours, held, rtol=5e-3, atol=50.0), (ours, held)


def test_rod_work_is_the_change_of_energy_plus_soil_and_friction_work(machine):
    payload, soil = 200.0, SOILS["I"]
    problem = PlanProblem(machine, CartesianPath((SHALLOW,), "digging"), RodLimits.of(machine),
                          sample_time=2e-4, load=Load(payload, soil))
    result = plan(problem, "quintic")
    j, c = result.joints, result.cylinders
    power = np.sum(result.forces * c.velocity, axis=1)
    model = urdf_model(machine, payload)
    data = model.createData()
    frame = model.getFrameId("tip")
    width = machine.extras["bucket_width_m"]
    energy, soil_power, friction_power = [], [], []
    cylinders = machine_cylinders(machine)
    for q, qd in zip(j.q, j.qd):
        energy.append(pin.computePotentialEnergy(model, data, q)
                      + pin.computeKineticEnergy(model, data, q, qd))
        pin.forwardKinematics(model, data, q, qd)
        pin.updateFramePlacements(model, data)
        tip = data.oMf[frame].translation
        v = pin.getFrameVelocity(model, data, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).linear
        fx, fy = tooth_force(soil.specific_cutting_resistance_pa * width, soil.normal_ratio,
                             -machine.o1_height, tip[1], v[0], v[1])
        soil_power.append(-(fx * v[0] + fy * v[1]))
    for k, cyl in enumerate(cylinders):
        v = c.velocity[:, k]
        friction_power.append((cyl.coulomb * np.tanh(v / 0.01) + cyl.viscous * v) * v)
    integral = lambda y: float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(j.t)))  # noqa: E731
    work = integral(power)
    other = energy[-1] - energy[0] + integral(np.array(soil_power)) + integral(
        np.sum(friction_power, axis=0))
    assert integral(np.array(soil_power)) > 1e3          # the cut does work on the soil
    assert abs(work - other) <= 1e-3 * integral(np.abs(power)), (work, other)


LOADS = [Load(), Load(450.0), Load(200.0, SOILS["I"])]
PATHS = {"digging": CartesianPath((SHALLOW,), "digging"),
         "joint": JointPath(np.array([[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491]]))}


@pytest.mark.parametrize("method", ["quintic", "lspb", "toppra", "min_jerk"])
@pytest.mark.parametrize("path", sorted(PATHS))
@pytest.mark.parametrize("load", range(len(LOADS)))
def test_every_plan_keeps_its_forces_and_valves_within_limits_on_a_dense_grid(
        machine, method, path, load):
    # limits, not speed, are under test: a loaded machine must not make it a budget test
    problem = PlanProblem(machine, PATHS[path], RodLimits.of(machine), load=LOADS[load],
                          budget_s=60.0)
    try:
        result = plan(problem, method)
    except Infeasible as error:        # soil below the ground on the joint move: said so
        assert path == "joint" and LOADS[load].soil is not None, error
        assert error.field == "load" and error.value > error.limit
        return
    # the motion returned, 20 times denser than its samples (not a plan made again: at a given
    # duration an optimiser may find another local optimum)
    t = np.linspace(0.0, result.duration, 20 * result.joints.t.size + 1)
    q, qd, qdd = result.motion.at(t)[:3]
    motion = rod_motion(machine, problem.load, q, qd, qdd)
    peaks = ForcePeaks.of(machine, motion)
    assert np.all(peaks.peak_force_ratio <= FORCE_MARGIN * (1 + 1e-4)), peaks.peak_force_ratio
    assert np.all(peaks.peak_valve_ratio <= VALVE_MARGIN * (1 + 1e-4)), peaks.peak_valve_ratio
    # the reported forces are the required ones, and the reported peaks are the dense ones
    sampled = rod_motion(machine, problem.load, result.joints.q, result.joints.qd,
                         result.joints.qdd)
    assert np.allclose(result.forces, sampled.force, rtol=1e-6, atol=1.0)
    reported = result.force_peaks
    assert np.all(peaks.peak_force <= reported.peak_force * (1 + 2e-3) + 1.0)
    assert np.all(reported.peak_valve_ratio <= VALVE_MARGIN * (1 + 1e-4))


def test_dynamics_off_plans_kinematically_and_still_reports_forces(machine):
    path = CartesianPath((DIGGING,), "digging")
    kinematic = plan(PlanProblem(machine, path, RodLimits.of(machine)), "toppra")
    off = plan(PlanProblem(machine, path, RodLimits.of(machine), load=Load(450.0),
                           dynamic_limits=False), "toppra")
    on = plan(PlanProblem(machine, path, RodLimits.of(machine), load=Load(450.0)), "toppra")
    assert off.duration == kinematic.duration and off.forces is not None
    assert off.force_peaks.peak_valve_ratio.max() > VALVE_MARGIN     # what planning avoids
    assert on.duration > off.duration
    assert on.force_peaks.peak_valve_ratio.max() <= VALVE_MARGIN * (1 + 1e-4)


def test_a_cut_too_deep_for_the_soil_is_infeasible_at_any_speed_with_the_deepest_cut(machine):
    path = CartesianPath((DIGGING,), "digging")
    problem = PlanProblem(machine, path, RodLimits.of(machine), load=Load(200.0, SOILS["II"]))
    for method in ("quintic", "lspb", "toppra"):
        with pytest.raises(Infeasible) as caught:
            plan(problem, method)
        error = caught.value
        assert error.field == "load" and error.value > error.limit
        facts = {d["field"]: d["value"] for d in error.details}
        assert facts["load"]["cylinder"] in ("boom", "stick", "bucket")
        assert facts["load"]["force_needed"] == pytest.approx(error.value)
        deepest = facts["path.depth"]
        assert 0.0 < deepest < DIGGING.depth
        # the deepest cut plans; a centimetre deeper does not
        feasible = dataclasses.replace(problem, path=CartesianPath(
            (dataclasses.replace(DIGGING, depth=deepest - 1e-3),), "digging"))
        assert plan(feasible, method).duration > 0
        deeper = dataclasses.replace(problem, path=CartesianPath(
            (dataclasses.replace(DIGGING, depth=deepest + 1e-2),), "digging"))
        with pytest.raises(Infeasible):
            plan(deeper, method)


def test_a_cut_whose_ends_cannot_be_held_names_no_depth(machine):
    """900 kg in soil IV (the attack's F35): the boom cannot hold the payload at the cut's start
    pose at rest (Pinocchio's RNEA on the URDF, gravity only, over the boom's lever from the
    tests' own vector geometry, against the relief force extending), so no depth is feasible
    and the refusal says so instead of a deepest cut of 0 m."""
    from tests.oracles import cylinder_lengths, tip_inverse

    problem = PlanProblem(machine, CartesianPath((dataclasses.replace(DIGGING, depth=0.3),),
                                                 "digging"), RodLimits.of(machine),
                          load=Load(900.0, SOILS["IV"]))
    from planning.simulation.hydraulics import HydraulicParameters

    q = np.atleast_2d(tip_inverse(machine, *DIGGING.start, DIGGING.bucket_angle[0]))[0]
    model = urdf_model(machine, 900.0)
    torque = pin.rnea(model, model.createData(), q, np.zeros(3), np.zeros(3))
    step = np.array([1e-6, 0.0, 0.0])
    lever = (cylinder_lengths(machine, (q + step)[None])[0, 0]
             - cylinder_lengths(machine, (q - step)[None])[0, 0]) / 2e-6
    boom = machine_cylinders(machine)[0]
    relief_force = HydraulicParameters.from_machine(machine).relief_pressure_pa * boom.piston_area
    assert abs(torque[0] / lever) > FORCE_MARGIN * relief_force
    for method in ("quintic", "toppra"):
        with pytest.raises(Infeasible) as caught:
            plan(problem, method)
        facts = {d["field"]: d["value"] for d in caught.value.details}
        assert "path.depth" in facts and facts["path.depth"] is None
        assert "no cut is feasible" in str(caught.value)


@pytest.mark.parametrize("payload, soil, field", [
    (901.0, None, "load.payload"), (-1.0, None, "load.payload"), (0.0, "V", "load.soil")])
def test_bad_loads_are_refused_naming_the_field(machine, payload, soil, field):
    with pytest.raises(InvalidProblem) as caught:
        Load.of(machine, payload, soil)
    assert caught.value.field == field


@pytest.mark.parametrize("boundary", [
    BoundaryState(end_velocity=np.array([0.01, 0.0, 0.0])),
    BoundaryState(start_acceleration=np.array([0.1, 0.0, 0.0]))])
def test_min_jerk_from_a_moving_state_plans_within_the_load_limits(machine, boundary):
    """Boundary rates with the dynamic limits on (they were refused, naming start_velocity,
    when the optimiser's plan broke the rows between its points by 0.02 %): honoured exactly,
    the rods within their limits and the forces and valves within theirs on a dense grid."""
    # samples 2 ms apart: the plan's snap near its moving end (24 intervals) leaves a 5 ms
    # grid's finite differences of the joint acceleration 2.2e-3 off, over their 2e-3 tolerance
    problem = PlanProblem(machine, PATHS["joint"], RodLimits.of(machine), boundary=boundary,
                          load=Load(), budget_s=60.0, sample_time=0.002)
    result = plan(problem, "min_jerk")
    q, qd, qdd, _ = result.motion.at(np.array([0.0, result.duration]))
    assert np.abs(qd[0] - boundary.start_velocity).max() < 1e-9
    assert np.abs(qd[1] - boundary.end_velocity).max() < 1e-9
    assert np.abs(qdd[0] - boundary.start_acceleration).max() < 1e-9
    assert np.abs(qdd[1] - boundary.end_acceleration).max() < 1e-9
    assert_valid_plan(problem, result, "min_jerk")
    t = np.linspace(0.0, result.duration, 20001)
    dense = rod_motion(machine, problem.load, *result.motion.at(t)[:3])
    peaks = ForcePeaks.of(machine, dense)
    assert np.all(peaks.peak_force_ratio <= FORCE_MARGIN * (1 + 1e-4)), peaks.peak_force_ratio
    assert np.all(peaks.peak_valve_ratio <= VALVE_MARGIN * (1 + 1e-4)), peaks.peak_valve_ratio
