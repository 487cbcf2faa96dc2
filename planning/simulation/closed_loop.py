"""``simulate``: a planned joint trajectory run on the plant under the controller.

Every ``Ts`` (the controller's sample time, 5 ms by default) the controller reads the rod
displacements and velocities of the plant, computes a command and holds it (zero-order hold)
while the plant integrates with its own fixed step (at most 1 ms; ``Ts / ceil(Ts / plant_step)``
exactly). Outputs are taken at the samples.

Controller (``controller.py``): the feedforward of each hold interval plus, for "pid", the
correction of equation (22) on the rod displacement error (a rod velocity). Actuators:

- ``"hydraulic"`` (default): the valve feedforward of ``feedforward.py`` (the spool command under
  which the controller's nominal chamber model, stepped as the plant steps its chambers,
  delivers the planned force at the interval's end: compressibility, the valve gain at the
  planned pressures, the nominal leaks and the nominal friction included),
  the correction added through the slope of the valve's steady flow gain at the planned force
  (``reference.py``), clipped to [-1, 1];
- ``"force"``: an ideal force actuator (no oil, no valve, no stroke-end or pressure limit). It
  applies the planned force of the interval (the nominal inverse dynamics with the planned load
  and the nominal seal friction, which the plant's cylinders have) plus a rod-velocity loop
  ``M_rod * FORCE_LOOP_BANDWIDTH * (v_desired + correction - v)`` on the sampled rod
  velocities (``M_rod`` the nominal model's rod-space inertia matrix, (3, 3), so that the loop
  does not couple the rods; ``v_desired`` the plan's rod velocities at the sample, which the
  sampled ``v`` are compared with).

The controller knows the nominal machine: its masses, gravity, the circuit of the machine file
(supply and tank pressures, bulk modulus, chamber volumes, the valve's orifice law, the valve
edges' and piston seals' nominal leaks), the nominal seal friction and the planned load
(``planned_payload_kg``, ``planned_soil``; by default the simulated payload and soil). It does
not know a load other than the planned one, the mass errors (``model_error``), ``hydraulics``
overrides (leaks other than the machine file's, a softer oil...) or the pump's limited flow;
those are the plant's. (``friction=False`` drops friction from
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
from planning.kinematics.tip import check_joint_angles, tip_pose
from planning.machine.model import JOINTS, Machine
from planning.simulation.controller import DEFAULT_SAMPLE_TIME, Controller, resolve_controller
from planning.simulation.hydraulics import (HydraulicParameters, PumpSupply, cylinder_hydraulics,
                                            hold_pressures, machine_cylinders, oil_column)
from planning.simulation.linkage_table import MARGIN, linkage_table
from planning.simulation.multibody import loaded_model
from planning.simulation.kernel import run_samples
from planning.simulation.plant import (STATE_SIZE, TOTALS_SIZE, build_plant, initial_state,
                                       levers, new_cache, soil_torques)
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

SAME = "same"
"""``planned_soil``'s default: the controller plans for the simulated soil."""

CHUNK_SAMPLES = 100
"""Controller samples per call of the compiled loop (the budget is checked between calls)."""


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
    _validate_payload(payload_kg, "payload_kg")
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


def _validate_payload(payload_kg, name: str) -> None:
    if not (isinstance(payload_kg, (int, float)) and math.isfinite(payload_kg)
            and payload_kg >= 0):
        raise InvalidProblem(f"{name} {payload_kg} kg must be finite and not negative",
                             field=name, value=payload_kg, limit=0.0)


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
             hydraulics: dict | None = None, friction: bool = True, supply="constant",
             planned_payload_kg: float | None = None, planned_soil=SAME,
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
    ``supply``: "constant" (the main relief's pressure, unlimited flow), "pump" (the machine
    file's pump, ``PumpSupply.from_machine``) or a ``PumpSupply``. ``planned_payload_kg`` and
    ``planned_soil``: the load the controller's feedforward plans for (default: the simulated
    ``payload_kg`` and ``soil``; ``planned_soil=None`` plans for no soil).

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
    _validate(plan_joints, actuator, payload_kg, plant_step, ctrl.sample_time, hold_time,
              time_budget_s)
    if ctrl.load_compensation and actuator != "hydraulic":
        raise InvalidProblem("load compensation moves the valve inverse: it needs the "
                             f"hydraulic actuator, not {actuator!r}",
                             field="controller.load_compensation", value=True,
                             limit=["hydraulic"])
    if planned_payload_kg is not None:
        _validate_payload(planned_payload_kg, "planned_payload_kg")
    soil = resolve_soil(soil)
    planned = (float(payload_kg if planned_payload_kg is None else planned_payload_kg),
               soil if planned_soil is SAME else resolve_soil(planned_soil))
    check_joint_angles(machine, plan_joints.q, field="plan.q")
    hydraulic = actuator == "hydraulic"
    substeps = int(math.ceil(ctrl.sample_time / plant_step - 1e-9))
    plant, reference = _plant_and_reference(machine, plan_joints, ctrl, hydraulic,
                                            float(payload_kg), soil, _mass_scale(model_error),
                                            hydraulics, friction, _supply(machine, supply),
                                            planned, hold_time, substeps)
    run = _closed_loop(machine, plant, reference, ctrl, hydraulic,
                       _start_state(plant, plan_joints, hydraulic, friction), substeps,
                       ctrl.sample_time / substeps, started, time_budget_s)
    column = oil_column(machine, plant.model, plant.params, plant.cylinders, plan_joints.q[0],
                        plant.table)
    return _result(machine, plant, reference, ctrl, actuator, float(payload_kg), soil,
                   ctrl.sample_time / substeps, substeps, run, column, started)


def _supply(machine: Machine, supply) -> PumpSupply | None:
    if isinstance(supply, PumpSupply):
        return supply
    if supply == "constant":
        return None
    if supply == "pump":
        return PumpSupply.from_machine(machine)
    raise InvalidProblem(f"unknown supply {supply!r}; known: ['constant', 'pump'] or a "
                         "PumpSupply", field="supply", value=str(supply),
                         limit=["constant", "pump"])


def _plant_and_reference(machine, plan_joints, ctrl, hydraulic, payload_kg, soil, scale,
                         hydraulics, friction, supply, planned, hold_time, substeps):
    """The plant (payload, soil, mass errors, parameter overrides, supply) and what the
    controller follows, computed on its model (the machine file, the planned load)."""
    plant_model = loaded_model(machine, payload_kg, tuple(float(v) for v in scale))
    params = HydraulicParameters.from_machine(machine, **(hydraulics or {}))  # the plant's
    # The controller knows the machine file, not the overrides: they perturb the plant only, so
    # a sensitivity study shows what a controller that does not know them would do.
    known = HydraulicParameters.from_machine(machine) if hydraulics else params
    known_cylinders = machine_cylinders(machine)
    cylinders = (cylinder_hydraulics(machine, params, loaded_model(machine)) if hydraulics
                 else known_cylinders)
    width = machine.extras.get("bucket_width_m", 0.0)
    if (soil is not None or planned[1] is not None) and not width > 0:
        raise InvalidProblem(f"machine '{machine.id}' has no hydraulics.bucket_width_m for the "
                             "digging resistance", field="soil")
    table = linkage_table(machine)
    plant = build_plant(machine, plant_model, table, params, cylinders, soil, width, friction,
                        supply)
    planned_payload, planned_soil = planned
    known_plant = build_plant(machine, loaded_model(machine, planned_payload), table, known,
                              known_cylinders, friction=friction)
    reference = build_reference(machine, known_plant, plan_joints, ctrl.sample_time, hold_time,
                                with_mass=not hydraulic, hydraulic=hydraulic,
                                load=(planned_payload, planned_soil), substeps=substeps)
    return plant, reference


def _start_state(plant, plan_joints, hydraulic, friction) -> np.ndarray:
    """The plan's first state, each cylinder delivering the plant's own inverse dynamics."""
    q0, qd0 = plan_joints.q[0], plan_joints.qd[0]
    start_torque = pin.rnea(plant.model, plant.model.createData(), q0, qd0, plan_joints.qdd[0])
    if plant.soil_resistance_per_depth > 0.0:
        start_torque = start_torque - np.array(soil_torques(plant, q0, qd0))
    _lengths, lever0 = levers(plant, *q0)
    params, pressures = plant.params, []
    for j, cyl in enumerate(plant.cylinders):
        speed = lever0[j] * qd0[j]
        force = start_torque[j] / lever0[j]
        if friction:
            force += cyl.coulomb * math.tanh(speed / params.friction_smoothing_speed_mps) \
                + cyl.viscous * speed
        pressures += (hold_pressures(params, cyl, speed, force, JOINTS[j])[1:] if hydraulic
                      else [0.0, 0.0])
    return initial_state(q0, qd0, pressures, params.relief_pressure_pa)


def _closed_loop(machine, plant, reference, ctrl, hydraulic, state, substeps, h, started,
                 budget):
    """Run the compiled loop over the samples in chunks (checking the wall-time budget between
    them); returns (states, rod speeds, commands, saturated, relief mask, totals)."""
    count = reference.t.size
    out = (np.empty((count, STATE_SIZE)), np.empty((count, 3)), np.empty((count, 3)),
           np.zeros((count, 3), dtype=np.bool_))
    # per cylinder: integral, derivative, last error, blocked; the filtered measured and
    # planned forces of load compensation
    memory = np.zeros((6, 3))
    gains = ctrl.gains
    table = (np.zeros((4, 3)) if gains is None
             else np.array([gains.kp, gains.ki, gains.kd, gains.n], dtype=float))
    cache, totals = new_cache(), np.zeros(TOTALS_SIZE)
    low = machine.joint_limits[:, 0] - MARGIN
    high = machine.joint_limits[:, 1] + MARGIN
    arrays = (*reference.arrays, np.array([ctrl.load_filter_share if hydraulic else 0.0]))
    limits = machine.max_speeds.astype(float)
    # The budget bounds the simulation's work, not numba's one-time compile (or cache load) of
    # the kernel in a fresh process: a first chunk that compiled restarts the clock.
    compiling = not run_samples.signatures
    first, relief = 0, 0
    while first < count:
        last = min(count, first + CHUNK_SAMPLES)
        reached, opened, diverged = run_samples(
            first, last, state, cache, totals, memory, gains is not None, table,
            ctrl.sample_time, limits, hydraulic, arrays, FORCE_LOOP_BANDWIDTH, substeps, h, low,
            high, *out, *plant.kernel)
        if compiling:
            started, compiling = time.perf_counter(), False
        relief |= opened
        if diverged:
            raise _diverged(machine, float(reference.t[reached]), tuple(state))
        first = reached
        if budget is not None and first < count and time.perf_counter() - started > budget:
            raise BudgetExceeded(
                f"simulation stopped at t = {reference.t[first]:.3f} s of "
                f"{reference.t[-1]:.3f} s: past its wall-time budget of {budget} s",
                field="time_budget_s", value=time.perf_counter() - started, limit=budget)
    if not np.all(np.isfinite(out[0])):
        raise _diverged(machine, float(reference.t[-1]), tuple(out[0][-1]))
    return (*out, relief, totals)


def _result(machine, plant, reference, ctrl, actuator, payload_kg, soil, h, substeps, run,
            column, started) -> SimulationResult:
    """Assemble the result; the wall time runs from ``started`` to just before the summary."""
    states, rod_speed, command, saturated, relief, totals = run
    q = states[:, :3]
    areas_a = np.array([c.piston_area for c in plant.cylinders])
    areas_b = np.array([c.annulus_area for c in plant.cylinders])
    if actuator == "hydraulic":
        pa, pb = states[:, 6:12:2], states[:, 7:12:2]
        force = areas_a * pa - areas_b * pb
    else:
        force = command
        pa = np.where(force > 0, force / areas_a, 0.0)
        pb = np.where(force < 0, -force / areas_b, 0.0)
        command = force / (areas_a * plant.params.relief_pressure_pa)
        over = np.maximum(pa, pb).max(axis=0) > plant.params.relief_pressure_pa
        relief = sum(1 << j for j in range(3) if over[j])
    actual = plant.table.levers(q)[0] - machine.min_lengths
    error = reference.displacement - actual
    tip_desired = tip_pose(machine, reference.q)
    tip_actual = tip_pose(machine, q)
    tip_error = tip_desired - tip_actual
    simulated = float(reference.t[-1] - reference.t[0])
    name = (("none" if ctrl.kind == "none" else f"pid:{ctrl.gains.name}")
            + ("+load_compensation" if ctrl.load_compensation else ""))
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
        summary=summary, supply_pressure=states[:, 12],
        supply_volumes=tuple(float(v) for v in totals))
