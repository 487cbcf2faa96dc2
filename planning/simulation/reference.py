"""What the controller is asked to follow: the plan at the controller's sample times.

The plan is a ``JointTrajectory``; the controller runs every ``Ts`` from the plan's first time
until ``hold_time`` past its last, holding the final pose. A planner's result carries its motion
(``JointTrajectory.motion``, a ``PlanMotion``): the reference is that motion, exact for the
method's time law. Samples given without one are joined by the quintic Hermite interpolant of
the sampled angle, rate and acceleration.

Per hold interval [t_k, t_k + Ts] the feedforward uses:

- the mean rod velocity ``(x_d(t_k + Ts) - x_d(t_k)) / Ts`` (m/s): the plan's rod travel over the
  interval, so that holding it for one sample moves the rod exactly as planned (holding the
  instantaneous velocity would lag by half a sample);
- the cylinder forces the plan needs (N), the planner's own (``dynamics.RodForceModel``):
  rigid-body inverse dynamics of the nominal machine with the planned payload, less the planned
  soil's force on the teeth along the planned motion, mapped to the rods by ``F_j = tau_j /
  (dL_j / dtheta_j)``, plus the nominal seal friction;
- for the ideal force actuator, those forces at mid-interval (seal friction included, as the
  plant's cylinders have it) and the nominal rod-space inertia matrix
  ``M_ij / (dL_i/dtheta_i dL_j/dtheta_j)`` (kg) there, for its velocity loop: the whole
  matrix, so that the loop's rods do not couple (with the diagonal alone a full bucket's
  coupling put the loop's discrete pole at -1.8 on ``paper-digging``, and it diverged);
- for the hydraulic actuator, the valve feedforward of ``feedforward.py``: the spool command
  ``u_k`` under which the controller's nominal chamber model (the machine file's circuit, its
  nominal leaks included, stepped as the plant steps it) delivers the planned force (inverse
  dynamics plus nominal seal friction) at the interval's end, compressibility and the valve gain
  at the planned pressures included. The PID's velocity correction ``c`` is added through the
  slope of the steady valve inverse at the planned force (``hydraulics.steady_valve_opening``,
  the ``du/dv`` the tuning's linearised loops use): the command is ``(v_ff + c) s_+`` for
  ``v_ff + c >= 0``, ``(v_ff + c) s_-`` below, ``s_+-`` the slopes of the extending and
  retracting branch and ``v_ff = u_k / s_(sign u_k)`` the feedforward expressed as a rod
  velocity, so that ``c = 0`` gives ``u_k`` exactly.

Rod quantities are rod displacements (m, length minus fully retracted length), as in the paper.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from planning.machine.model import Machine
from planning.simulation.feedforward import valve_feedforward
from planning.simulation.hydraulics import hold_pressures, open_valve_speed_squared
from planning.simulation.linkage_table import hermite_coefficients
from planning.simulation.plant import Plant
from planning.trajectory import JointTrajectory


def joint_state_at(plan: JointTrajectory, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q, qd, qdd) (rad, rad/s, rad/s^2), each (M, 3), at ``times`` (s).

    The plan's motion when it carries one, else the quintic Hermite interpolant of its samples;
    before the first sample the first pose, after the last the last pose, both at rest.
    """
    t = plan.t
    times = np.asarray(times, dtype=float)
    inside = (times >= t[0]) & (times <= t[-1])
    if plan.motion is not None:
        q, qd, qdd, _ = plan.motion.at(times - t[0])
        return _held(plan, times, inside, q, qd, qdd)
    i = np.clip(np.searchsorted(t, times, side="right") - 1, 0, t.size - 2)
    h = (t[i + 1] - t[i])[:, None]
    s = np.clip(times[:, None] - t[i][:, None], 0.0, None)
    c = hermite_coefficients(h, plan.q[i], plan.qd[i], plan.qdd[i], plan.q[i + 1],
                             plan.qd[i + 1], plan.qdd[i + 1])
    c = np.moveaxis(c, -1, 0)   # (6, M, 3)
    q = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))))
    qd = c[1] + s * (2 * c[2] + s * (3 * c[3] + s * (4 * c[4] + s * 5 * c[5])))
    qdd = 2 * c[2] + s * (6 * c[3] + s * (12 * c[4] + s * 20 * c[5]))
    return _held(plan, times, inside, q, qd, qdd)


def _held(plan: JointTrajectory, times, inside, q, qd, qdd):
    """The motion where ``inside``, else the first or the last pose at rest."""
    end = np.where(times[:, None] < plan.t[0], plan.q[0], plan.q[-1])
    q = np.where(inside[:, None], q, end)
    qd = np.where(inside[:, None], qd, 0.0)
    qdd = np.where(inside[:, None], qdd, 0.0)
    return q, qd, qdd


@dataclass(frozen=True)
class Reference:
    """The plan at controller samples ``t`` (K,) and the feedforward per hold interval.

    ``q``, ``qd`` (K, 3) desired joints (rad, rad/s); ``displacement``, ``velocity`` (K, 3) desired
    rod displacement (m) and rate (m/s); ``hold_velocity``, ``hold_force`` (K, 3) and
    ``hold_mass`` (K, 3, 3) the feedforward of the interval starting at each sample (m/s, N, kg;
    see the module notes).
    For the hydraulic actuator (else ``None``): ``valve_command`` (K, 3) the valve feedforward
    ``u_k``, ``valve_velocity`` (K, 3) it as a rod velocity ``v_ff`` (m/s), ``valve_slope``
    (K, 3, 2) the slopes ``s_+``, ``s_-`` (s/m; ``inf`` where the supply cannot move the rod
    that way against the planned force), ``planned_pressure`` (K + 1, 3, 2) the nominal model's
    chamber pressures p_A, p_B at the interval ends (Pa); ``hold_force`` then includes the
    nominal seal friction.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    displacement: np.ndarray
    velocity: np.ndarray
    hold_velocity: np.ndarray
    hold_force: np.ndarray
    hold_mass: np.ndarray
    valve_command: np.ndarray | None = None
    valve_velocity: np.ndarray | None = None
    valve_slope: np.ndarray | None = None
    planned_pressure: np.ndarray | None = None
    nominal_valves: np.ndarray | None = None
    """(3, 3) per cylinder the controller's piston and annulus areas (m^2) and the slope of the
    open valve's squared speed in the force, K_v^2 / (A_A^3 + A_B^3) (m^2/(s^2 N)): what load
    compensation reads the measured force and moves the valve inverse with (valves only)."""

    @property
    def arrays(self) -> tuple[np.ndarray, ...]:
        """What the compiled loop reads per sample: desired displacement and velocity, hold
        force and mass, valve velocity and slopes ((K, 3, 2); zeros for the force actuator), and
        the nominal valves (``nominal_valves``; zeros for the force actuator)."""
        valve_velocity = (np.zeros_like(self.hold_force) if self.valve_velocity is None
                          else self.valve_velocity)
        slope = (np.zeros(self.hold_force.shape + (2,)) if self.valve_slope is None
                 else self.valve_slope)
        nominal = np.zeros((3, 3)) if self.nominal_valves is None else self.nominal_valves
        return tuple(np.ascontiguousarray(a, dtype=float) for a in (
            self.displacement, self.velocity, self.hold_force, self.hold_mass, valve_velocity,
            slope, nominal))


def controller_times(plan: JointTrajectory, sample_time: float, hold_time: float) -> np.ndarray:
    """(K,) sample times from the plan's start, every ``sample_time``, until at least the plan's
    end plus ``hold_time``."""
    span = plan.duration + hold_time
    count = int(np.ceil(span / sample_time - 1e-9)) + 1
    return plan.t[0] + sample_time * np.arange(count)


def build_reference(machine: Machine, known: Plant, plan: JointTrajectory, sample_time: float,
                    hold_time: float, with_mass: bool = True, hydraulic: bool = True,
                    load: tuple = (0.0, None), substeps: int = 5) -> Reference:
    """The reference and feedforward for ``plan`` on the controller's model: ``known``, a plant
    of the nominal machine with the machine file's circuit, planning for ``load`` (the planned
    payload, kg, and soil, a ``Soil`` or None).

    Desired rod displacements and rates at the samples, and the lengths and levers of the
    feedforward, come from the machine's linkage table (agreeing with the exact chain to
    ~1e-13). The forces are the planner's: ``dynamics.RodForceModel.required`` (rigid-body
    inverse dynamics with the planned payload, the planned soil's force at the planned motion,
    seal friction). ``hydraulic`` asks for the valve feedforward; without it the force actuator's
    mid-interval forces and, with ``with_mass``, its rod-space inertia matrix (the seal friction
    in the forces of both unless ``known`` has none). ``substeps``: the valve feedforward's
    chamber steps per sample, the plant's (5 at its default step of 1 ms and Ts = 5 ms).
    """
    t = controller_times(plan, sample_time, hold_time)
    knots = np.append(t, t[-1] + sample_time)
    table = known.table
    knot_q, knot_qd, _knot_qdd = joint_state_at(plan, knots)
    knot_length, knot_lever = table.levers(knot_q)
    q, qd = knot_q[:-1], knot_qd[:-1]
    displacement = knot_length[:-1] - machine.min_lengths
    velocity = knot_lever[:-1] * qd
    hold_velocity = np.diff(knot_length, axis=0) / sample_time
    # (imported here: planning.dynamics imports planning.simulation's soil law)
    from planning.dynamics.load import Load
    from planning.dynamics.rod_forces import RodForceModel

    forces = RodForceModel.of(machine, Load(*load))
    if not hydraulic:
        mid_q, mid_qd, mid_qdd = joint_state_at(plan, t + 0.5 * sample_time)
        mid_lever = table.levers(mid_q)[1]
        force = forces.required(mid_q, mid_qd, mid_qdd, mid_lever)
        if not known.friction:
            force -= forces.friction(mid_lever * mid_qd)
        inertia = np.zeros(mid_q.shape + (3,))
        if with_mass:
            data = known.model.createData()
            for k, a in enumerate(mid_q):
                pin.crba(known.model, data, a)
                inertia[k] = np.triu(data.M) + np.triu(data.M, 1).T
        return Reference(t, q, qd, displacement, velocity, hold_velocity, force,
                         inertia / (mid_lever[:, :, None] * mid_lever[:, None, :]))
    params, cylinders = known.params, known.cylinders
    # the rod where the plan has it and the force it needs at each of the model's chamber steps
    # (every substeps-th a sample), and the plan's impulse over each interval: the trapezoid
    # on those steps, as the plant's velocity Verlet applies a force (Simpson's rule on the
    # samples and middles instead doubled the tooth's error of TOPP-RA's plans: its
    # acceleration steps fall inside the intervals)
    steps = knots[0] + (sample_time / substeps) * np.arange(t.size * substeps + 1)
    steps[::substeps] = knots
    step_q, step_qd, step_qdd = joint_state_at(plan, steps)
    step_length, step_lever = table.levers(step_q)
    step_force = forces.required(step_q, step_qd, step_qdd, step_lever)
    if not known.friction:
        step_force -= forces.friction(step_lever * step_qd)
    step_x = step_length - machine.min_lengths
    force = step_force[::substeps]
    impulse = (0.5 * (sample_time / substeps) * (step_force[1:] + step_force[:-1])
               ).reshape(t.size, substeps, 3).sum(axis=1)
    speed = knot_lever[0] * knot_qd[0]
    command = np.empty((t.size, 3))
    pressure = np.empty((t.size + 1, 3, 2))
    for j, cyl in enumerate(cylinders):
        _u, pa, pb = hold_pressures(params, cyl, float(speed[j]), float(force[0, j]),
                                    cyl.name)
        command[:, j], model = valve_feedforward(params, cyl, step_x[:, j], force[:, j],
                                                 sample_time, (pa, pb), substeps,
                                                 impulse[:, j])
        pressure[:, j] = model[::substeps]
    # the steady inverse's slopes at the interval's mean planned force (its midpoint to O(Ts^2))
    hold_force = 0.5 * (force[1:] + force[:-1])
    capacity = np.stack([np.array([open_valve_speed_squared(c, params, hold_force[:, j], extend)
                                   for j, c in enumerate(cylinders)]).T
                         for extend in (True, False)], axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = np.where(capacity > 0, 1.0 / np.sqrt(np.maximum(capacity, 1e-300)), np.inf)
        branch = np.where(command >= 0, slope[..., 0], slope[..., 1])
        valve_velocity = np.where(command == 0, 0.0,
                                  np.where(np.isfinite(branch), command / branch,
                                           np.copysign(np.inf, command)))
    nominal = np.array([[c.piston_area, c.annulus_area,
                         c.valve_gain**2 / (c.piston_area**3 + c.annulus_area**3)]
                        for c in cylinders])
    return Reference(t, q, qd, displacement, velocity, hold_velocity, hold_force,
                     np.zeros(hold_force.shape + (3,)), command, valve_velocity, slope,
                     pressure, nominal)
