"""What every planner takes and gives: ``PlanProblem`` in, ``PlanResult`` out.

Like Ruckig's input/output parameters: the problem states the machine, the geometric path, the
boundary state, the limits and the sampling; the result holds the sampled joint and cylinder
trajectories, the tip, and diagnostics. All arrays are time-major, columns boom, stick, bucket.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from planning.errors import InvalidProblem
from planning.machine.model import JOINTS, Machine
from planning.trajectory import CylinderTrajectory, JointTrajectory

DEFAULT_SAMPLE_TIME = 0.005
"""s: the paper's controller sampling time Ts."""

DEFAULT_MAX_SAMPLES = 100_000


@dataclass(frozen=True)
class RodLimits:
    """Per-cylinder rod limits: speed (m/s) and acceleration (m/s^2), shape (3,) each."""

    max_speed: np.ndarray
    max_acceleration: np.ndarray

    @classmethod
    def of(cls, machine: Machine, max_speed=None, max_acceleration=None) -> "RodLimits":
        """The machine's limits, optionally tightened per cylinder (``None`` entries keep them).

        Overrides may only tighten: a plan faster than the machine's rated rod speed is refused.
        """
        speed, acceleration = machine.max_speeds.copy(), machine.max_accelerations.copy()
        for name, target, override in (("max_speed", speed, max_speed),
                                       ("max_acceleration", acceleration, max_acceleration)):
            for j, value in enumerate(override if override is not None else [None] * 3):
                if value is None:
                    continue
                if not (0 < value <= target[j]):
                    raise InvalidProblem(
                        f"limits.{name}.{JOINTS[j]} = {value} must be positive and at most the "
                        f"machine's {target[j]}", field=f"limits.{name}.{JOINTS[j]}",
                        value=value, limit=float(target[j]))
                target[j] = value
        return cls(speed, acceleration)


@dataclass(frozen=True)
class JointPath:
    """Joint-space waypoints (rad), shape (M, 3), M >= 2, visited in order."""

    waypoints: np.ndarray

    kind = "joint"


@dataclass(frozen=True)
class CartesianPath:
    """A tooth-tip path followed exactly: tip paths (``planning.paths.tip_paths``) traversed one
    after another, each from rest to rest. ``kind`` names where it came from (levelling, ...)."""

    segments: tuple
    kind: str = "cartesian"


@dataclass(frozen=True)
class BoundaryState:
    """Joint velocity (rad/s) and acceleration (rad/s^2) at the path's start and end, (3,) each."""

    start_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    start_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))
    end_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    end_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def at_rest(self) -> bool:
        """True when the motion starts and ends at rest."""
        return not any(np.any(v) for v in (self.start_velocity, self.start_acceleration,
                                            self.end_velocity, self.end_acceleration))


@dataclass(frozen=True)
class PlanProblem:
    """A planning request: follow ``path`` on ``machine`` within ``limits``.

    ``duration`` (s) None asks for the shortest duration the limits allow. Samples are taken every
    ``sample_time`` (s) from 0, with a last sample at the duration; at most ``max_samples``.
    """

    machine: Machine
    path: JointPath | CartesianPath
    limits: RodLimits
    boundary: BoundaryState = field(default_factory=BoundaryState)
    duration: float | None = None
    sample_time: float = DEFAULT_SAMPLE_TIME
    max_samples: int = DEFAULT_MAX_SAMPLES


@dataclass(frozen=True)
class CylinderPeaks:
    """Largest |rod speed| (m/s) and |rod acceleration| (m/s^2) per cylinder, (3,) each."""

    speed: np.ndarray
    acceleration: np.ndarray


@dataclass(frozen=True)
class PlanResult:
    """A sampled plan and what the planner knows about it.

    ``shortest_duration`` (s) is the shortest the method allows on this path under the limits;
    ``peaks`` are checked on a grid denser than the samples.
    """

    method: str
    joints: JointTrajectory
    cylinders: CylinderTrajectory
    tip: np.ndarray                 # (N, 3): x (m), y (m), bucket angle (rad)
    shortest_duration: float
    peaks: CylinderPeaks
    limits: RodLimits
    diagnostics: dict = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """Planned duration (s)."""
        return self.joints.duration
