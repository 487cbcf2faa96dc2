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
from planning.planners.diagnostics import PlanDiagnostics
from planning.trajectory import CylinderTrajectory, JointTrajectory, PlanMotion

DEFAULT_SAMPLE_TIME = 0.005
"""s: the paper's controller sampling time Ts."""

DEFAULT_MAX_SAMPLES = 100_000

MIN_DURATION = 1e-3
"""s: the shortest plan (or optimised segment) the library makes; a shorter request is refused."""
MAX_DURATION = 3600.0
"""s: the longest plan the library makes; searches for the shortest duration stop there."""
MIN_JERK_WAYPOINTS = 8
"""Most joint waypoints of one min_jerk problem: its solver's build time and memory grow with
them (8: about 2,000 variables and 3,000 rows, 1.5-4 s to build and 70 MB on this 2-core machine;
16: 3.4 s unloaded and 145 MB), and the build must fit in a request's budget."""


@dataclass(frozen=True)
class RodLimits:
    """Per-cylinder rod limits, shape (3,) each, and an optional total pump flow.

    ``max_speed`` (m/s) bounds |rod velocity|; ``max_extend_speed`` and ``max_retract_speed``
    (m/s, at most ``max_speed``) bound it by direction; ``max_acceleration`` (m/s^2) bounds
    |rod acceleration|. ``max_pump_flow`` (m^3/s, None for no limit) bounds the oil the rods draw
    together: sum of piston area x extend speed + annulus area x retract speed. ``max_jerk``
    (m/s^3) bounds |rod jerk| for the ``jerk_limited`` method (None: not bounded).
    """

    max_speed: np.ndarray
    max_acceleration: np.ndarray
    max_extend_speed: np.ndarray
    max_retract_speed: np.ndarray
    piston_area: np.ndarray
    annulus_area: np.ndarray
    max_pump_flow: float | None = None
    max_jerk: np.ndarray | None = None

    @classmethod
    def of(cls, machine: Machine, max_speed=None, max_acceleration=None, max_extend_speed=None,
           max_retract_speed=None, max_pump_flow: float | None = None,
           max_jerk=None) -> "RodLimits":
        """The machine's limits, optionally tightened per cylinder (``None`` entries keep them).

        Overrides may only tighten: a plan faster than the machine's rated rod speed is refused.
        """
        speed = _tightened("max_speed", machine.max_speeds, max_speed)
        acceleration = _tightened("max_acceleration", machine.max_accelerations,
                                  max_acceleration)
        extend = _tightened("max_extend_speed", speed, max_extend_speed)
        retract = _tightened("max_retract_speed", speed, max_retract_speed)
        if max_pump_flow is not None and not max_pump_flow > 0:
            raise InvalidProblem(f"limits.max_pump_flow = {max_pump_flow} must be positive",
                                 field="limits.max_pump_flow", value=max_pump_flow, limit=0.0)
        return cls(speed, acceleration, extend, retract,
                   np.array([c.piston_area for c in machine.cylinders]),
                   np.array([c.annulus_area for c in machine.cylinders]), max_pump_flow,
                   _tightened("max_jerk", machine.max_jerks, max_jerk))


def _tightened(name: str, ceiling: np.ndarray, override) -> np.ndarray:
    values = np.array(ceiling, dtype=float)
    for j, value in enumerate(override if override is not None else [None] * 3):
        if value is None:
            continue
        if not (0 < value <= ceiling[j]):
            raise InvalidProblem(
                f"limits.{name}.{JOINTS[j]} = {value} must be positive and at most "
                f"{ceiling[j]}", field=f"limits.{name}.{JOINTS[j]}", value=value,
                limit=float(ceiling[j]))
        values[j] = value
    return values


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
    """Joint velocity (rad/s) and acceleration (rad/s^2) at the path's start and end, and the
    joint jerk (rad/s^3) at the start (``jerk_limited`` only), (3,) each. ``start_jerk`` None:
    not given, free (the jerk may jump at the start, as at any knot of a time law); given, it
    is held. ``start_acceleration_given`` / ``end_acceleration_given``: the request stated
    that acceleration (zero included), so a method that otherwise chooses it from a moving
    start (TOPP-RA) holds it, and along a curved path an unstated one is s'' = 0 there (not the
    joint acceleration 0, which a curved path cannot have while it moves: ``stated``)."""

    start_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    start_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))
    end_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    end_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))
    start_jerk: np.ndarray | None = None
    start_acceleration_given: bool = False
    end_acceleration_given: bool = False

    def stated_acceleration(self, end: str) -> np.ndarray | None:
        """The joint acceleration (rad/s^2) at ``end`` (``start`` or ``end``), or None when it is
        unstated from a moving state: zero and not given (a non-zero one is always stated)."""
        acceleration = getattr(self, f"{end}_acceleration")
        if (getattr(self, f"{end}_acceleration_given") or np.any(acceleration)
                or not np.any(getattr(self, f"{end}_velocity"))):
            return acceleration
        return None

    @property
    def at_rest(self) -> bool:
        """True when the motion starts and ends at rest (jerk included)."""
        return not any(np.any(v) for v in (self.start_velocity, self.start_acceleration,
                                            self.end_velocity, self.end_acceleration,
                                            self.start_jerk if self.start_jerk is not None
                                            else 0.0))


@dataclass(frozen=True)
class PlanProblem:
    """A planning request: follow ``path`` on ``machine`` within ``limits``.

    ``duration`` (s) None asks for the shortest duration the limits allow (for ``min_jerk``: the
    best trade of ``time_weight`` (rad^2/s^6) x T against the jerk integral). Samples are taken
    every ``sample_time`` (s) from 0, with a last sample at the duration; at most
    ``max_samples``. ``budget_s`` (s) bounds the wall time of an optimiser. ``load``
    (``planning.dynamics.load.Load``, None: none) is the payload and soil the plan is made for:
    with it the result carries the required rod forces, and with ``dynamic_limits`` the plan keeps
    the cylinder force and valve capacity limits (``planning.constraints``) too.
    """

    machine: Machine
    path: JointPath | CartesianPath
    limits: RodLimits
    boundary: BoundaryState = field(default_factory=BoundaryState)
    duration: float | None = None
    sample_time: float = DEFAULT_SAMPLE_TIME
    max_samples: int = DEFAULT_MAX_SAMPLES
    time_weight: float | None = None
    budget_s: float = 10.0
    load: object = None
    dynamic_limits: bool = True


@dataclass(frozen=True)
class CylinderPeaks:
    """Largest |rod speed| (m/s), extend and retract speed (m/s) and |rod acceleration| (m/s^2)
    per cylinder, (3,) each, and the largest total pump flow (m^3/s); |rod jerk| (m/s^3) where
    the method bounds it (else None)."""

    speed: np.ndarray
    acceleration: np.ndarray
    extend_speed: np.ndarray
    retract_speed: np.ndarray
    pump_flow: float
    jerk: np.ndarray | None = None

    def scaled(self, stretch: float) -> "CylinderPeaks":
        """The peaks after stretching time by ``stretch``: rates / stretch, accelerations /
        stretch^2, jerks / stretch^3."""
        return CylinderPeaks(self.speed / stretch, self.acceleration / stretch**2,
                             self.extend_speed / stretch, self.retract_speed / stretch,
                             self.pump_flow / stretch,
                             None if self.jerk is None else self.jerk / stretch**3)

    @staticmethod
    def worst(peaks: list["CylinderPeaks"]) -> "CylinderPeaks":
        """The largest of each peak over several plans (segments)."""
        jerks = [p.jerk for p in peaks]
        jerk = None if any(j is None for j in jerks) else np.max(jerks, axis=0)
        if len(peaks) == 1:     # the same numbers as the general case, without its reductions
            only = peaks[0]
            return CylinderPeaks(only.speed, only.acceleration, only.extend_speed,
                                 only.retract_speed, np.float64(only.pump_flow), jerk)
        return CylinderPeaks(*(np.max([getattr(p, name) for p in peaks], axis=0)
                               for name in ("speed", "acceleration", "extend_speed",
                                            "retract_speed", "pump_flow")), jerk)


@dataclass(frozen=True)
class PlanResult:
    """A sampled plan and what the planner knows about it.

    ``shortest_duration`` (s) is the shortest the method allows on this path under the limits;
    ``peaks`` are the exact peaks of the motion returned (``planning.planners.peaks``).
    """

    method: str
    joints: JointTrajectory
    cylinders: CylinderTrajectory
    tip: np.ndarray                 # (N, 3): x (m), y (m), bucket angle (rad)
    shortest_duration: float | None  # None when the method did not compute it
    peaks: CylinderPeaks
    limits: RodLimits
    diagnostics: PlanDiagnostics = field(default_factory=PlanDiagnostics)
    forces: np.ndarray | None = None   # (N, 3) required net rod force (N, + extends) per sample
    force_peaks: object = None         # planning.constraints.ForcePeaks, with a load

    @property
    def duration(self) -> float:
        """Planned duration (s)."""
        return self.joints.duration

    @property
    def motion(self) -> PlanMotion:
        """The plan's joint motion at any time (``planning.trajectory.PlanMotion``): exact for
        the method's time law; the samples are it at the sample times."""
        return self.joints.motion
