"""Tooth-tip kinematics of the planar boom-stick-bucket chain.

World frame: origin at O1, x away from the machine, y up. ``q`` columns are theta2, theta3, theta4
(rad); the bucket angle psi = theta2 + theta3 + theta4 is the bucket frame's angle in the world.
"""

from __future__ import annotations

import numpy as np

from planning.errors import Unreachable
from planning.kinematics.backend import ops_for
from planning.kinematics.bounds import first_outside

ANGLE_ROUND_OFF = 1e-12
"""rad: angles this close outside a joint range count as at its end."""
from planning.machine.model import JOINTS, Machine


def tip_pose(machine: Machine, q) -> np.ndarray:
    """(..., 3) array of tip x (m), y (m) and bucket angle psi (rad) for joint angles ``q``."""
    q = np.asarray(q, dtype=float)
    l1, l2, l3 = machine.segment_lengths
    a2 = q[..., 0]
    a3 = a2 + q[..., 1]
    psi = a3 + q[..., 2]
    x = l1 * np.cos(a2) + l2 * np.cos(a3) + l3 * np.cos(psi)
    y = l1 * np.sin(a2) + l2 * np.sin(a3) + l3 * np.sin(psi)
    return np.stack([x, y, psi], axis=-1)


def degrees_hint(angle: float) -> str:
    """A hint for an angle (rad) beyond a full turn, most likely given in degrees; else ""."""
    if abs(angle) <= 2 * np.pi:
        return ""
    return (f" ({angle:g} looks like degrees: angles are in radians, {angle:g} deg = "
            f"{np.radians(angle):.4f} rad)")


def check_joint_angles(machine: Machine, q, field: str = "joints", rows: bool = False) -> None:
    """Raise ``Unreachable`` naming the first joint angle outside its range.

    The error's field is ``{field}.{joint}.{sample}``, or ``{field}.{sample}.{column}`` with
    ``rows`` (for lists of [theta2, theta3, theta4] rows such as waypoints).
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    low, high = machine.joint_limits[:, 0], machine.joint_limits[:, 1]
    outside = first_outside(q, low, high, ANGLE_ROUND_OFF)
    if outside is not None:
        i, j = outside
        value = float(q[i, j])
        raise Unreachable(
            f"{JOINTS[j]} angle {value:.6f} rad at sample {i} is outside the joint range "
            f"[{low[j]:.6f}, {high[j]:.6f}] rad (where the {JOINTS[j]} cylinder reaches its ends)"
            + degrees_hint(value),
            field=f"{field}.{i}.{j}" if rows else f"{field}.{JOINTS[j]}.{i}", value=value,
            limit=[float(low[j]), float(high[j])])


def elbow_sign(machine: Machine) -> float:
    """The excavator's elbow branch: the sign of the stick angle over its range (-1 on a backhoe,
    whose stick folds under the boom)."""
    return float(np.sign(machine.joint_limits[1].mean()) or -1.0)


def inverse_kinematics(machine: Machine, x, y, psi):
    """(theta2, theta3, theta4) for a tip pose, as an expression: numpy, ``Jet`` or CasADi.

    No reach or range checks and no wrapping by whole turns: ``joints_for_tip`` adds those. The
    wrist (pin O3) is the tip moved back along the bucket axis; the boom and stick then form a
    two-link arm on the machine's elbow branch.
    """
    ops = ops_for(x, y, psi)
    l1, l2, l3 = machine.segment_lengths
    wx = x - l3 * ops.cos(psi)
    wy = y - l3 * ops.sin(psi)
    cos3 = (wx * wx + wy * wy - (l1 * l1 + l2 * l2)) / (2.0 * l1 * l2)
    theta3 = elbow_sign(machine) * ops.arccos(cos3)
    theta2 = ops.atan2(wy, wx) - ops.atan2(l2 * ops.sin(theta3), l1 + l2 * ops.cos(theta3))
    return theta2, theta3, psi - theta2 - theta3


def wrist_reach_error(machine: Machine, pose, field: str = "tip") -> Unreachable | None:
    """An ``Unreachable`` for the first (N, 3) pose whose wrist O3 is out of reach, or None."""
    pose = np.atleast_2d(np.asarray(pose, dtype=float))
    x, y, psi = pose[:, 0], pose[:, 1], pose[:, 2]
    l1, l2, l3 = machine.segment_lengths
    radius = np.hypot(x - l3 * np.cos(psi), y - l3 * np.sin(psi))
    out = (radius > l1 + l2) | (radius < abs(l1 - l2))
    if not out.any():
        return None
    i = int(np.argmax(out))
    return Unreachable(
        f"tip ({x[i]:.4f}, {y[i]:.4f}) m with bucket angle {psi[i]:.4f} rad puts the bucket pin "
        f"O3 {radius[i]:.4f} m from O1; reachable is [{abs(l1 - l2):.4f}, {l1 + l2:.4f}] m"
        + degrees_hint(float(psi[i])),
        field=f"{field}.{i}", value=[float(x[i]), float(y[i]), float(psi[i])],
        limit=[abs(l1 - l2), l1 + l2])


def whole_turns(machine: Machine, q) -> np.ndarray:
    """(N, 3) multiples of 2 pi to subtract so that theta2 and theta4 sit nearest their ranges."""
    q = np.atleast_2d(q)
    middle = machine.joint_limits.mean(axis=1)
    turns = np.round((q - middle) / (2 * np.pi))
    turns[:, 1] = 0.0
    return 2 * np.pi * turns


def joints_for_tip(machine: Machine, pose, field: str = "tip") -> np.ndarray:
    """Inverse kinematics: (N, 3) tip poses (x m, y m, psi rad) -> (N, 3) joint angles (rad).

    Takes the excavator's elbow branch; theta2 and theta4 are brought into their ranges by whole
    turns where possible. Raises ``Unreachable`` for a wrist point out of reach or a joint out of
    range, naming the sample.
    """
    pose = np.atleast_2d(np.asarray(pose, dtype=float))
    error = wrist_reach_error(machine, pose, field)
    if error is not None:
        raise error
    q = np.stack(inverse_kinematics(machine, pose[:, 0], pose[:, 1], pose[:, 2]), axis=-1)
    q = q - whole_turns(machine, q)
    check_joint_angles(machine, q, field)
    return q
