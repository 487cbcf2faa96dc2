"""Sampled trajectories: frozen, validated, time-major arrays.

``JointTrajectory`` holds joint angles and their derivatives (rad, rad/s, rad/s^2, rad/s^3);
``CylinderTrajectory`` holds pin-to-pin cylinder lengths and their derivatives (m, m/s, m/s^2), so
joint and cylinder units never mix. Arrays have shape (N,) for time and (N, 3) otherwise, columns
boom, stick, bucket. Both are read-only after construction.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from planning.kinematics.cylinders import cylinder_motion, rod_displacements
from planning.machine.model import Machine


def _freeze(obj, names) -> None:
    t = np.asarray(obj.t, dtype=float)
    if t.ndim != 1 or t.size < 2 or not np.all(np.diff(t) > 0):
        raise ValueError("t must be a 1-D array of at least 2 strictly increasing times")
    object.__setattr__(obj, "t", t)
    t.setflags(write=False)
    for name in names:
        value = np.asarray(getattr(obj, name), dtype=float)
        if value.shape != (t.size, 3):
            raise ValueError(f"{name} must have shape ({t.size}, 3), got {value.shape}")
        if not np.all(np.isfinite(value)):
            raise ValueError(f"{name} must be finite")
        value.setflags(write=False)
        object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class JointTrajectory:
    """Joint motion sampled at times ``t`` (s)."""

    t: np.ndarray
    q: np.ndarray       # rad
    qd: np.ndarray      # rad/s
    qdd: np.ndarray     # rad/s^2
    qddd: np.ndarray    # rad/s^3

    def __post_init__(self) -> None:
        _freeze(self, [f.name for f in fields(self) if f.name != "t"])

    @property
    def duration(self) -> float:
        """Last sample time minus first (s)."""
        return float(self.t[-1] - self.t[0])


@dataclass(frozen=True)
class CylinderTrajectory:
    """Cylinder motion sampled at times ``t`` (s): lengths pin to pin and rod displacements."""

    t: np.ndarray
    length: np.ndarray          # m
    displacement: np.ndarray    # m, length minus fully retracted length
    velocity: np.ndarray        # m/s
    acceleration: np.ndarray    # m/s^2

    def __post_init__(self) -> None:
        _freeze(self, [f.name for f in fields(self) if f.name != "t"])

    @classmethod
    def from_joints(cls, machine: Machine, joints: JointTrajectory) -> "CylinderTrajectory":
        """Cylinder motion of a joint trajectory by the chain rule through the linkage."""
        length, velocity, acceleration = cylinder_motion(machine, joints.q, joints.qd, joints.qdd)
        return cls(joints.t, length, rod_displacements(machine, length), velocity, acceleration)
