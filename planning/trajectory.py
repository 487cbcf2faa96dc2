"""Joint motion as a function of time, and sampled trajectories: frozen, validated, time-major
arrays.

``PlanMotion`` is a plan's joint motion at any time, exact for its method's time law;
``JointTrajectory`` holds joint angles and their derivatives (rad, rad/s, rad/s^2, rad/s^3) at
sample times, and the motion they sample when it is known; ``CylinderTrajectory`` holds
pin-to-pin cylinder lengths and their derivatives (m, m/s, m/s^2), so joint and cylinder units
never mix. Arrays have shape (N,) for time and (N, 3) otherwise, columns boom, stick, bucket.
All are read-only after construction.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import NamedTuple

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


class JointStates(NamedTuple):
    """Joint motion at M times: each (M, 3)."""

    q: np.ndarray       # rad
    qd: np.ndarray      # rad/s
    qdd: np.ndarray     # rad/s^2
    qddd: np.ndarray    # rad/s^3


Piece = Callable[[np.ndarray], JointStates]
"""One piece of a motion: times (M,) s from the piece's start, within it -> its ``JointStates``."""


@dataclass(frozen=True, eq=False)
class PlanMotion:
    """A plan's joint motion from 0 to ``duration`` (s): ``pieces`` one after another, piece i
    from ``starts[i]`` to ``starts[i + 1]`` (s; ``starts`` (P + 1,), from 0 to the duration).

    Each piece is the method's own motion (a quintic spline, a path q(s) with a time law s(t),
    an optimiser's piecewise polynomial), so ``at`` is exact for that time law. ``knots``: per
    piece, the times from its start (s) where a derivative may jump (a spline's knots, a time
    law's switches, an optimiser's knots), from 0 to the piece's duration; between two the
    motion is smooth, which the exact peak search of a motion relies on
    (``planning.planners.peaks.motion_peaks``). Omitted: each piece is smooth."""

    starts: np.ndarray
    pieces: tuple[Piece, ...]
    knots: tuple[np.ndarray, ...] | None = None

    def __post_init__(self) -> None:
        starts = np.asarray(self.starts, dtype=float)
        if starts.shape != (len(self.pieces) + 1,) or starts[0] != 0.0 or \
                not np.all(np.diff(starts) > 0):
            raise ValueError("starts must be 0 and then each piece's end, strictly increasing")
        starts.setflags(write=False)
        object.__setattr__(self, "starts", starts)
        given = self.knots or [()] * len(self.pieces)
        if len(given) != len(self.pieces):
            raise ValueError("knots must be given for every piece")
        knots = []
        for length, inner in zip(np.diff(starts), given):
            inner = np.asarray(inner, dtype=float)
            inner = inner[(inner > 0.0) & (inner < length)]
            piece_knots = np.unique(np.concatenate([[0.0], inner, [length]]))
            piece_knots.setflags(write=False)
            knots.append(piece_knots)
        object.__setattr__(self, "knots", tuple(knots))

    @classmethod
    def of_piece(cls, piece: Piece, duration: float, knots=()) -> "PlanMotion":
        """One piece lasting ``duration`` (s), smooth between its ``knots`` (s)."""
        return cls(np.array([0.0, duration]), (piece,), (knots,))

    @property
    def duration(self) -> float:
        """s."""
        return float(self.starts[-1])

    def at(self, t) -> JointStates:
        """Joint angles, rates, accelerations and jerks at times ``t`` (M,) s, clipped to
        [0, duration]: four (M, 3) arrays. A time on a boundary belongs to the later piece."""
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.duration)
        if len(self.pieces) == 1:
            return JointStates(*self.pieces[0](t))
        index = np.clip(np.searchsorted(self.starts, t, side="right") - 1, 0,
                        len(self.pieces) - 1)
        out = np.zeros((4, t.size, 3))
        for i, piece in enumerate(self.pieces):
            mask = index == i
            if mask.any():
                out[:, mask] = piece(t[mask] - self.starts[i])
        return JointStates(*out)


@dataclass(frozen=True)
class JointTrajectory:
    """Joint motion sampled at times ``t`` (s); ``motion`` the motion sampled, when known (a
    planner's result has it; samples given as such have None)."""

    t: np.ndarray
    q: np.ndarray       # rad
    qd: np.ndarray      # rad/s
    qdd: np.ndarray     # rad/s^2
    qddd: np.ndarray    # rad/s^3
    motion: PlanMotion | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        _freeze(self, [f.name for f in fields(self) if f.name not in ("t", "motion")])

    @classmethod
    def of(cls, motion: PlanMotion, t) -> "JointTrajectory":
        """``motion`` sampled at times ``t`` (s), keeping the motion."""
        return cls(np.asarray(t, dtype=float), *motion.at(t), motion=motion)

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
    def from_joints(cls, machine: Machine, joints: JointTrajectory,
                    derivatives=None) -> "CylinderTrajectory":
        """Cylinder motion of a joint trajectory by the chain rule through the linkage
        (``derivatives``: ``cylinders.cylinder_derivatives`` at its angles, if the caller has
        them)."""
        length, velocity, acceleration = cylinder_motion(machine, joints.q, joints.qd, joints.qdd,
                                                         derivatives)
        return cls(joints.t, length, rod_displacements(machine, length), velocity, acceleration)
