"""``simulate``: a planned joint trajectory run on the plant under the controller.

Every ``Ts`` (the controller's sample time, 5 ms by default) the controller reads the rod
displacements and velocities of the plant, computes a command and holds it (zero-order hold)
while the plant integrates with its own fixed step (at most 1 ms; ``Ts / ceil(Ts / plant_step)``
exactly). Outputs are taken at the samples.

Controller (``controller.py``): the feedforward of each hold interval plus, for "pid", the
correction of equation (22) on the rod displacement error (a rod velocity). Actuators:

- ``"hydraulic"`` (default): the valve feedforward of ``feedforward.py`` (the spool command under
  which the controller's nominal chamber model delivers the planned force at the interval's end:
  compressibility, the valve gain at the planned pressures and the nominal friction included),
  the correction added through the slope of the valve's steady flow gain at the planned force
  (``reference.py``), clipped to [-1, 1];
- ``"force"``: an ideal force actuator (no oil, no valve, no stroke-end or pressure limit). It
  applies the nominal inverse-dynamics force of the interval plus a rod-velocity loop
  ``m_nominal * FORCE_LOOP_BANDWIDTH * (v_desired + correction - v)`` on the sampled rod
  velocity (``m_nominal`` the rod-space inertia of the nominal model; ``v_desired`` the plan's
  rod velocity at the sample, which the sampled ``v`` is compared with).

The controller knows the nominal machine: its masses, gravity, the circuit of the machine file
(supply and tank pressures, bulk modulus, chamber volumes, the valve's orifice law) and the
nominal seal friction. It does not know the payload, the soil, the mass errors
(``model_error``) or the leaks; those are the plant's. (``friction=False`` drops friction from
both: it switches the machine's friction model off, not the controller's knowledge of it.)

The start state is steady: the plan's first pose and rates, each cylinder at the valve opening
and pressures that deliver the plant's own inverse-dynamics force there (``hold_pressures``), the
controller's integrators at zero.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pinocchio as pin

from planning.errors import BudgetExceeded, InvalidProblem
from planning.kinematics.cylinders import cylinder_lengths
from planning.kinematics.tip import check_joint_angles, tip_pose
from planning.machine.model import JOINTS, Machine
from planning.simulation.bodies import lumped_bodies
from planning.simulation.controller import DEFAULT_SAMPLE_TIME, Controller, resolve_controller
from planning.simulation.hydraulics import (HydraulicParameters, cylinder_hydraulics,
                                            hold_pressures, oil_column)
from planning.simulation.linkage_table import MARGIN, linkage_table
from planning.simulation.multibody import build_model, joint_bounds
from planning.simulation.plant import advance, build_plant, levers
from planning.simulation.reference import build_reference
from planning.simulation.result import (CylinderSamples, JointSamples, SimulationResult,
                                        SimulationSummary, TipSamples)
from planning.simulation.soil import resolve_soil
from planning.trajectory import JointTrajectory

MAX_PLANT_STEP = 1e-3
"""s: the largest plant step accepted."""

FORCE_LOOP_BANDWIDTH = 40.0
"""rad/s: the ideal force actuator's rod-velocity loop (a 25 ms time constant; with Ts = 5 ms its
discrete pole sits at 1 - 40 * 0.005 = 0.8)."""

ACTUATORS = ("hydraulic", "force")


def _mass_scale(model_error) -> np.ndarray:
    if model_error is None:
        return np.ones(3)
    scale = np.asarray(model_error, dtype=float)
    if scale.shape not in ((), (3,)):
        raise InvalidProblem("model_error must be one mass scale factor or three (boom, stick, "
                             "bucket)", field="model_error", value=scale.tolist())
    return np.broadcast_to(scale, (3,)).copy()


def _validate(plan, actuator, payload_kg, plant_step, sample_time, hold_time, budget):
    if not isinstance(plan, JointTrajectory):
        raise InvalidProblem("plan_joints must be a JointTrajectory", field="plan")
    if actuator not in ACTUATORS:
        raise InvalidProblem(f"unknown actuator {actuator!r}; known: {list(ACTUATORS)}",
                             field="actuator", value=str(actuator), limit=list(ACTUATORS))
    if not (isinstance(payload_kg, (int, float)) and math.isfinite(payload_kg)
            and payload_kg >= 0):
        raise InvalidProblem(f"payload {payload_kg} kg must be finite and not negative",
                             field="payload_kg", value=payload_kg, limit=0.0)
    if not (math.isfinite(plant_step) and 0 < plant_step <= MAX_PLANT_STEP):
        raise InvalidProblem(f"plant step {plant_step} s must be in (0, {MAX_PLANT_STEP}] s",
                             field="plant_step", value=plant_step, limit=MAX_PLANT_STEP)
    if not (math.isfinite(sample_time) and plant_step <= sample_time <= 0.1):
        raise InvalidProblem(f"sample time {sample_time} s must be in [plant_step, 0.1] s",
                             field="sample_time", value=sample_time, limit=[plant_step, 0.1])
    if not (math.isfinite(hold_time) and hold_time >= 0):
        raise InvalidProblem(f"hold time {hold_time} s must not be negative", field="hold_time",
                             value=hold_time, limit=0.0)
    if budget is not None and not budget > 0:
        raise InvalidProblem(f"time budget {budget} s must be positive", field="time_budget_s",
                             value=budget, limit=0.0)


def _diverged(machine: Machine, t: float, state) -> InvalidProblem:
    low = machine.joint_limits[:, 0] - MARGIN
    high = machine.joint_limits[:, 1] + MARGIN
    for j in range(3):
        value = state[j]
        if not (math.isfinite(value) and low[j] <= value <= high[j]):
            return InvalidProblem(
                f"the simulation diverged: at t = {t:.3f} s the {JOINTS[j]} joint is at "
                f"{value:.4f} rad, more than {MARGIN} rad past its range "
                f"[{machine.joint_limits[j, 0]:.4f}, {machine.joint_limits[j, 1]:.4f}] rad (its "
                f"rod past a stroke end): the loop is unstable with these gains on this plant, "
                f"or the load is beyond the machine", field=f"controller.{JOINTS[j]}",
                value=float(value), limit=[float(low[j]), float(high[j])])
    return InvalidProblem(f"the simulation diverged at t = {t:.3f} s: a state is not finite",
                          field="controller", value=[float(v) for v in state])


def simulate(machine: Machine, plan_joints: JointTrajectory, *, controller="pid",
             actuator: str = "hydraulic", payload_kg: float = 0.0, soil=None,
             model_error=None, plant_step: float = MAX_PLANT_STEP,
             sample_time: float | None = None, hold_time: float = 0.0,
             hydraulics: dict | None = None, friction: bool = True,
             time_budget_s: float | None = None) -> SimulationResult:
    """Simulate ``plan_joints`` on ``machine``; see the module notes for the model.

    ``controller``: "pid" (default gains), "none" (feedforward only), a gain set name
    ("paper_table1", "tuned"), ``PidGains`` or a ``Controller``. ``actuator``: "hydraulic" or
    "force". ``payload_kg``: soil in the bucket (kg, point mass at the bucket's centre of mass).
    ``soil``: ``None``, a category "I" ... "IV" or a ``soil.Soil``. ``model_error``: plant mass
    scale factor(s) against the nominal model (one, or boom, stick, bucket). ``plant_step`` (s,
    <= 1 ms), ``sample_time`` (s, default the controller's Ts = 5 ms), ``hold_time`` (s simulated
    past the plan's end holding its last pose), ``hydraulics``: overrides of the plant's
    ``[hydraulics]`` parameters by key (the controller's model keeps the machine file's),
    ``friction`` False drops cylinder friction (from the plant and the controller's model).

    Raises ``InvalidProblem`` for bad parameters or a run that diverges (a joint more than
    ``linkage_table.MARGIN`` past its range), ``Unreachable`` for a plan outside the joint range,
    ``BudgetExceeded`` past ``time_budget_s`` of wall time.
    """
    started = time.perf_counter()
    ctrl: Controller = resolve_controller(
        controller, DEFAULT_SAMPLE_TIME if sample_time is None else float(sample_time))
    if sample_time is not None and ctrl.sample_time != sample_time:
        raise InvalidProblem(f"sample_time {sample_time} s disagrees with the controller's "
                             f"{ctrl.sample_time} s: give one of them", field="sample_time",
                             value=sample_time, limit=ctrl.sample_time)
    ts = ctrl.sample_time
    _validate(plan_joints, actuator, payload_kg, plant_step, ts, hold_time, time_budget_s)
    soil = resolve_soil(soil)
    check_joint_angles(machine, plan_joints.q, field="plan.q")
    scale = _mass_scale(model_error)
    hydraulic = actuator == "hydraulic"

    bounds = joint_bounds(machine)
    nominal = build_model(machine, bounds=bounds)
    plant_model = build_model(machine, lumped_bodies(machine, float(payload_kg), scale), bounds)
    params = HydraulicParameters.from_machine(machine, **(hydraulics or {}))  # the plant's
    cylinders = cylinder_hydraulics(machine, params, nominal)
    # The controller knows the machine file, not the overrides: they perturb the plant only, so
    # a sensitivity study shows what a controller that does not know them would do.
    known = HydraulicParameters.from_machine(machine) if hydraulics else params
    known_cylinders = cylinder_hydraulics(machine, known, nominal) if hydraulics else cylinders
    width = machine.extras.get("bucket_width_m", 0.0)
    if soil is not None and not width > 0:
        raise InvalidProblem(f"machine '{machine.id}' has no hydraulics.bucket_width_m for the "
                             "digging resistance", field="soil")
    plant = build_plant(machine, plant_model, linkage_table(machine), params, cylinders, soil,
                        width, friction)
    reference = build_reference(machine, nominal, plan_joints, ts, hold_time, plant.table,
                                with_mass=not hydraulic,
                                hydraulics=(known, known_cylinders) if hydraulic else None,
                                friction=friction)
    substeps = int(math.ceil(ts / plant_step - 1e-9))
    h = ts / substeps

    # Start: the plan's first state, each cylinder delivering the plant's own inverse dynamics.
    q0, qd0 = plan_joints.q[0], plan_joints.qd[0]
    start_torque = pin.rnea(plant_model, plant_model.createData(), q0, qd0, plan_joints.qdd[0])
    _lengths, lever0 = levers(plant, *q0)
    pressures = []
    for j, cyl in enumerate(cylinders):
        speed = lever0[j] * qd0[j]
        force = start_torque[j] / lever0[j]
        if friction:
            force += cyl.coulomb * math.tanh(speed / params.friction_smoothing_speed_mps) \
                + cyl.viscous * speed
        if hydraulic:
            _u, pa, pb = hold_pressures(params, cyl, speed, force, JOINTS[j])
        else:
            pa, pb = 0.0, 0.0
        pressures += [pa, pb]
    state = tuple(float(v) for v in (*q0, *qd0, *pressures))   # plain floats: fast steps

    count = reference.t.size
    rows = []          # per sample: q, rod velocities, net forces, pA, pB, command, saturated
    relief = 0
    integral, derivative, last_error = [0.0] * 3, [0.0] * 3, [0.0] * 3   # PidState, unpacked
    blocked = [0.0, 0.0, 0.0]
    gains = ctrl.gains
    if gains is not None:
        kp, kd = list(gains.kp), list(gains.kd)
        ki_ts = [ki * ts for ki in gains.ki]
        decay = [1.0 - n * ts for n in gains.n]
    limits = machine.max_speeds.tolist()
    push_limit = [c.piston_area * params.relief_pressure_pa for c in cylinders]
    desired = reference.displacement.tolist()
    desired_velocity = reference.velocity.tolist()
    hold_force = reference.hold_force.tolist()
    hold_mass = reference.hold_mass.tolist()
    if hydraulic:
        valve_velocity = reference.valve_velocity.tolist()
        extend_slope = reference.valve_slope[..., 0].tolist()
        retract_slope = reference.valve_slope[..., 1].tolist()
    low0, low1, low2 = (machine.joint_limits[:, 0] - MARGIN).tolist()
    high0, high1, high2 = (machine.joint_limits[:, 1] + MARGIN).tolist()
    lengths, lever = levers(plant, state[0], state[1], state[2])
    cache = (*lengths, *lever, None, None, None)
    lm0, lm1, lm2 = plant.min_lengths
    for k in range(count):
        rods = (cache[0] - lm0, cache[1] - lm1, cache[2] - lm2, cache[3] * state[3],
                cache[4] * state[4], cache[5] * state[5])
        command = [0.0, 0.0, 0.0]
        clipped = [False, False, False]
        target = desired[k]
        for j in range(3):
            correction = 0.0
            if gains is not None:
                # controller.pid_update, inlined (a call and a named tuple per cylinder per
                # sample cost ~5 % of the run); the tests replay pid_update on the errors
                error = target[j] - rods[j]
                last = error if k == 0 else last_error[j]
                step = ki_ts[j] * last
                if not (blocked[j] and step * blocked[j] > 0.0):
                    value = integral[j] + step
                    integral[j] = limits[j] if value > limits[j] else (
                        -limits[j] if value < -limits[j] else value)
                derivative[j] = decay[j] * derivative[j] + kd[j] * (error - last)
                last_error[j] = error
                correction = kp[j] * error + integral[j] + derivative[j]
            if hydraulic:
                # the valve feedforward plus the correction through the steady inverse's slope
                # (reference.py); an infinite slope (no supply margin that way) saturates
                speed = valve_velocity[k][j] + correction
                if speed > 0.0:
                    u = speed * extend_slope[k][j]
                elif speed < 0.0:
                    u = speed * retract_slope[k][j]
                else:
                    u = 0.0
                if u > 1.0:
                    command[j], clipped[j], blocked[j] = 1.0, True, 1.0
                elif u < -1.0:
                    command[j], clipped[j], blocked[j] = -1.0, True, -1.0
                else:
                    command[j], blocked[j] = u, 0.0
            else:
                command[j] = hold_force[k][j] + hold_mass[k][j] * FORCE_LOOP_BANDWIDTH * (
                    desired_velocity[k][j] + correction - rods[3 + j])
        rows.append((state, rods[3:], command, clipped))
        if k == count - 1:
            break
        state, opened, cache = advance(plant, state, command, substeps, h, hydraulic, cache)
        relief |= opened
        if not (low0 <= state[0] <= high0 and low1 <= state[1] <= high1
                and low2 <= state[2] <= high2):
            raise _diverged(machine, float(reference.t[k + 1]), state)
        if time_budget_s is not None and time.perf_counter() - started > time_budget_s:
            raise BudgetExceeded(
                f"simulation stopped at t = {reference.t[k + 1]:.3f} s of "
                f"{reference.t[-1]:.3f} s: past its wall-time budget of {time_budget_s} s",
                field="time_budget_s", value=time.perf_counter() - started,
                limit=time_budget_s)

    states = np.array([r[0] for r in rows])
    q_out = states[:, :3]
    rod_speed_out = np.array([r[1] for r in rows])
    command_out = np.array([r[2] for r in rows])
    saturated_out = np.array([r[3] for r in rows], dtype=bool)
    areas_a = np.array([c.piston_area for c in cylinders])
    areas_b = np.array([c.annulus_area for c in cylinders])
    if hydraulic:
        pa_out, pb_out = states[:, 6::2], states[:, 7::2]
        force_out = areas_a * pa_out - areas_b * pb_out
    else:
        force_out = command_out
        pa_out = np.where(force_out > 0, force_out / areas_a, 0.0)
        pb_out = np.where(force_out < 0, -force_out / areas_b, 0.0)
        command_out = force_out / np.array(push_limit)
        over = np.maximum(pa_out, pb_out).max(axis=0) > params.relief_pressure_pa
        relief = sum(1 << j for j in range(3) if over[j])
    if not np.all(np.isfinite(states)):
        raise _diverged(machine, float(reference.t[-1]), tuple(states[-1]))

    column = oil_column(machine, plant_model, params, cylinders, q0)
    return _result(machine, reference, ctrl, actuator, float(payload_kg), soil, h, substeps,
                   q_out, rod_speed_out, force_out, pa_out, pb_out, command_out, saturated_out,
                   relief, column, started)


def _result(machine, reference, ctrl, actuator, payload_kg, soil, h, substeps, q, rod_speed,
            force, pa, pb, command, saturated, relief, column, started) -> SimulationResult:
    """Assemble the result; the wall time runs from ``started`` to just before the summary."""
    actual = cylinder_lengths(machine, q) - machine.min_lengths
    error = reference.displacement - actual
    tip_desired = tip_pose(machine, reference.q)
    tip_actual = tip_pose(machine, q)
    tip_error = tip_desired - tip_actual
    simulated = float(reference.t[-1] - reference.t[0])
    name = "none" if ctrl.kind == "none" else f"pid:{ctrl.gains.name}"
    wall = time.perf_counter() - started
    summary = SimulationSummary(
        controller=name, gains=ctrl.gains, actuator=actuator, sample_time_s=ctrl.sample_time,
        plant_step_s=h, payload_kg=payload_kg, soil=soil.name if soil else None,
        max_abs_error=np.abs(error).max(axis=0), rms_error=np.sqrt((error**2).mean(axis=0)),
        tip_max_abs_error_x=float(np.abs(tip_error[:, 0]).max()),
        tip_max_abs_error_y=float(np.abs(tip_error[:, 1]).max()),
        tip_rms_error_x=float(np.sqrt((tip_error[:, 0] ** 2).mean())),
        tip_rms_error_y=float(np.sqrt((tip_error[:, 1] ** 2).mean())),
        peak_force=np.abs(force).max(axis=0), peak_pressure=np.maximum(pa, pb).max(axis=0),
        valve_saturated=saturated.any(axis=0), valve_saturated_fraction=saturated.mean(axis=0),
        relief_opened=np.array([bool(relief >> j & 1) for j in range(3)]),
        oil_column_hz=column.per_cylinder_hz, oil_column_coupled_hz=column.coupled_hz,
        oil_column_damping=column.damping_ratio, simulated_time_s=simulated, wall_time_s=wall,
        real_time_factor=simulated / wall if wall > 0 else math.inf,
        plant_steps=substeps * (reference.t.size - 1))
    return SimulationResult(
        t=reference.t,
        joints=JointSamples(reference.q, q),
        cylinders=CylinderSamples(reference.displacement, actual, error, reference.velocity,
                                  rod_speed, force, pa, pb, command),
        tip=TipSamples(tip_desired[:, 0], tip_desired[:, 1], tip_actual[:, 0], tip_actual[:, 1],
                       tip_error[:, 0], tip_error[:, 1]),
        summary=summary)
