"""Tooth-tip kinematics of the planar boom-stick-bucket chain.

World frame: origin at O1, x away from the machine, y up. ``q`` columns are theta2, theta3, theta4
(rad); the bucket angle psi = theta2 + theta3 + theta4 is the bucket frame's angle in the world.
"""

from __future__ import annotations

import numpy as np

from planning.errors import Unreachable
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


def check_joint_angles(machine: Machine, q, field: str = "joints", rows: bool = False) -> None:
    """Raise ``Unreachable`` naming the first joint angle outside its range.

    The error's field is ``{field}.{joint}.{sample}``, or ``{field}.{sample}.{column}`` with
    ``rows`` (for lists of [theta2, theta3, theta4] rows such as waypoints).
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    low, high = machine.joint_limits[:, 0], machine.joint_limits[:, 1]
    bad = (q < low - 1e-12) | (q > high + 1e-12)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        value = float(q[i, j])
        raise Unreachable(
            f"{JOINTS[j]} angle {value:.6f} rad at sample {i} is outside the joint range "
            f"[{low[j]:.6f}, {high[j]:.6f}] rad (where the {JOINTS[j]} cylinder reaches its ends)",
            field=f"{field}.{i}.{j}" if rows else f"{field}.{JOINTS[j]}.{i}", value=value,
            limit=[float(low[j]), float(high[j])])


def joints_for_tip(machine: Machine, pose, field: str = "tip") -> np.ndarray:
    """Inverse kinematics: (N, 3) tip poses (x m, y m, psi rad) -> (N, 3) joint angles (rad).

    Takes the excavator's elbow branch, the sign of the stick angle over its range (theta3 < 0 on
    a backhoe: the stick folds under the boom). The bucket angle is brought into its range by whole
    turns where possible. Raises ``Unreachable`` for a wrist point out of reach or a joint out of
    range, naming the sample.
    """
    pose = np.atleast_2d(np.asarray(pose, dtype=float))
    x, y, psi = pose[:, 0], pose[:, 1], pose[:, 2]
    l1, l2, l3 = machine.segment_lengths
    wx = x - l3 * np.cos(psi)
    wy = y - l3 * np.sin(psi)
    r2 = wx**2 + wy**2
    cos3 = (r2 - l1**2 - l2**2) / (2 * l1 * l2)
    out = np.abs(cos3) > 1.0
    if out.any():
        i = int(np.argmax(out))
        radius = float(np.sqrt(r2[i]))
        raise Unreachable(
            f"tip ({x[i]:.4f}, {y[i]:.4f}) m with bucket angle {psi[i]:.4f} rad at sample {i} "
            f"puts the bucket pin O3 {radius:.4f} m from O1; reachable is "
            f"[{abs(l1 - l2):.4f}, {l1 + l2:.4f}] m",
            field=f"{field}.{i}", value=[float(x[i]), float(y[i]), float(psi[i])],
            limit=[abs(l1 - l2), l1 + l2])
    elbow = np.sign(machine.joint_limits[1].mean()) or -1.0
    theta3 = elbow * np.arccos(cos3)
    theta2 = np.arctan2(wy, wx) - np.arctan2(l2 * np.sin(theta3), l1 + l2 * np.cos(theta3))
    theta2 = np.remainder(theta2 + np.pi, 2 * np.pi) - np.pi
    theta4 = psi - theta2 - theta3
    low, high = machine.joint_limits[2]
    middle = 0.5 * (low + high)
    theta4 = theta4 - 2 * np.pi * np.round((theta4 - middle) / (2 * np.pi))
    q = np.stack([theta2, theta3, theta4], axis=-1)
    check_joint_angles(machine, q, field)
    return q
