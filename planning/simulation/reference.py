"""What the controller is asked to follow: the plan at the controller's sample times.

The plan (a ``JointTrajectory``) is sampled at its own times; the controller runs every ``Ts`` from
the plan's first time until ``hold_time`` past its last, holding the final pose. Between plan
samples the joint motion is the quintic Hermite interpolant of the sampled angle, rate and
acceleration, which reproduces the quintic planner's polynomials exactly inside a segment.

Per hold interval [t_k, t_k + Ts] the feedforward uses:

- the mean rod velocity ``(x_d(t_k + Ts) - x_d(t_k)) / Ts`` (m/s): the plan's rod travel over the
  interval, so that holding it for one sample moves the rod exactly as planned (holding the
  instantaneous velocity would lag by half a sample);
- the cylinder forces of the controller's nominal rigid-body model along the plan at mid-interval
  (N): inverse dynamics ``tau = RNEA(q, qd, qdd)`` (gravity and inertia, empty bucket, no
  friction, no soil), mapped to the rods by ``F_j = tau_j / (dL_j / dtheta_j)``;
- the nominal rod-space inertia ``M_jj / (dL_j/dtheta_j)^2`` (kg) at mid-interval, for the ideal
  force actuator's velocity loop.

Rod quantities are rod displacements (m, length minus fully retracted length), as in the paper.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from planning.kinematics.cylinders import cylinder_derivatives
from planning.machine.model import Machine
from planning.simulation.linkage_table import LinkageTable, hermite_coefficients
from planning.trajectory import JointTrajectory


def joint_state_at(plan: JointTrajectory, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q, qd, qdd) (rad, rad/s, rad/s^2), each (M, 3), at ``times`` (s).

    Quintic Hermite between samples; before the first sample the first pose, after the last the
    last pose, both at rest.
    """
    t = plan.t
    times = np.asarray(times, dtype=float)
    inside = (times >= t[0]) & (times <= t[-1])
    i = np.clip(np.searchsorted(t, times, side="right") - 1, 0, t.size - 2)
    h = (t[i + 1] - t[i])[:, None]
    s = np.clip(times[:, None] - t[i][:, None], 0.0, None)
    c = hermite_coefficients(h, plan.q[i], plan.qd[i], plan.qdd[i], plan.q[i + 1],
                             plan.qd[i + 1], plan.qdd[i + 1])
    c = np.moveaxis(c, -1, 0)   # (6, M, 3)
    q = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))))
    qd = c[1] + s * (2 * c[2] + s * (3 * c[3] + s * (4 * c[4] + s * 5 * c[5])))
    qdd = 2 * c[2] + s * (6 * c[3] + s * (12 * c[4] + s * 20 * c[5]))
    end = np.where(times[:, None] < t[0], plan.q[0], plan.q[-1])
    q = np.where(inside[:, None], q, end)
    qd = np.where(inside[:, None], qd, 0.0)
    qdd = np.where(inside[:, None], qdd, 0.0)
    return q, qd, qdd


@dataclass(frozen=True)
class Reference:
    """The plan at controller samples ``t`` (K,) and the feedforward per hold interval.

    ``q``, ``qd`` (K, 3) desired joints (rad, rad/s); ``displacement``, ``velocity`` (K, 3) desired
    rod displacement (m) and rate (m/s); ``hold_velocity``, ``hold_force``, ``hold_mass`` (K, 3)
    the feedforward of the interval starting at each sample (m/s, N, kg; see the module notes).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    displacement: np.ndarray
    velocity: np.ndarray
    hold_velocity: np.ndarray
    hold_force: np.ndarray
    hold_mass: np.ndarray


def controller_times(plan: JointTrajectory, sample_time: float, hold_time: float) -> np.ndarray:
    """(K,) sample times from the plan's start, every ``sample_time``, until at least the plan's
    end plus ``hold_time``."""
    span = plan.duration + hold_time
    count = int(np.ceil(span / sample_time - 1e-9)) + 1
    return plan.t[0] + sample_time * np.arange(count)


def build_reference(machine: Machine, nominal: pin.Model, plan: JointTrajectory,
                    sample_time: float, hold_time: float, table: LinkageTable,
                    with_mass: bool = True) -> Reference:
    """The reference and feedforward for ``plan`` on the controller's ``nominal`` model.

    Desired rod displacements and rates at the samples come from the exact chain; the lengths
    and levers of the feedforward from the machine's linkage ``table`` (agreeing to ~1e-13).
    ``with_mass`` False leaves ``hold_mass`` at zero (only the force actuator uses it).
    """
    t = controller_times(plan, sample_time, hold_time)
    q, qd, _qdd = joint_state_at(plan, t)
    length, lever, _second = cylinder_derivatives(machine, q)
    displacement = length - machine.min_lengths
    velocity = lever * qd
    knots = np.append(t, t[-1] + sample_time)
    hold_velocity = np.diff(table.evaluate(joint_state_at(plan, knots)[0])[0], axis=0) \
        / sample_time
    mid_q, mid_qd, mid_qdd = joint_state_at(plan, t + 0.5 * sample_time)
    mid_lever = table.evaluate(mid_q)[1]
    data = nominal.createData()
    rnea = pin.rnea
    torque = np.array([rnea(nominal, data, a, b, c) for a, b, c in zip(mid_q, mid_qd, mid_qdd)])
    if with_mass:
        inertia = np.array([np.diag(pin.crba(nominal, data, a)) for a in mid_q])
    else:
        inertia = np.zeros_like(mid_q)
    return Reference(t, q, qd, displacement, velocity, hold_velocity, torque / mid_lever,
                     inertia / mid_lever**2)
