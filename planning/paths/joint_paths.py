"""Joint-space geometric paths q(s), s in [0, 1], with exact derivatives dq/ds, d2q/ds2, d3q/ds3.

A ``TipFollowingPath`` is the inverse kinematics of a tip path, evaluated on jets, so the teeth
follow the tip path exactly; a ``StraightJointPath`` moves all joints in proportion.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Protocol

import numpy as np
from scipy.interpolate import make_interp_spline

from planning.errors import InvalidProblem, Unreachable
from planning.kinematics.cylinders import cylinder_lengths
from planning.kinematics.jet import Jet
from planning.kinematics.jet_tape import Tape, trace
from planning.kinematics.bounds import first_outside
from planning.kinematics.tip import (ANGLE_ROUND_OFF, check_joint_angles, inverse_kinematics,
                                     whole_turns, wrist_reach_error)
from planning.machine.model import JOINTS, Machine
from planning.paths.prepared import (PREPARED_PATH_BYTES, ByteBoundedCache, PreparedPath,
                                     path_key)

VALIDATION_POINTS = 2001
"""Points of s at which a path is checked for reach."""
RANGE_POINTS_PER_INTERVAL = 64
"""Grid points of s per smooth interval of a path (at least ``RANGE_POINTS``) that bracket each
joint's extrema before they are refined (``planning.planners.peaks``)."""
RANGE_POINTS = 257


def check_joint_waypoints(machine: Machine, waypoints) -> np.ndarray:
    """Joint waypoints (M, 3) rad as an array: at least two, finite, inside the joint ranges,
    no two consecutive ones equal (every segment must move); else ``InvalidProblem`` naming
    the waypoint (field ``path.waypoints``)."""
    array = np.asarray(waypoints, dtype=float)
    if array.ndim != 2 or array.shape[1] != 3 or array.shape[0] < 2:
        raise InvalidProblem(f"waypoints must have shape (M, 3) with M >= 2, got {array.shape}",
                             field="path.waypoints")
    if not np.all(np.isfinite(array)):
        raise InvalidProblem("waypoints must be finite", field="path.waypoints")
    check_joint_angles(machine, array, field="path.waypoints", rows=True)
    refuse_repeated(array, "rad")
    return array


def refuse_repeated(waypoints: np.ndarray, unit: str) -> None:
    """``InvalidProblem`` naming the first of the (M, 3) ``waypoints`` (joint angles in rad, or
    rod lengths in m: ``unit``) equal to the one before it, to 1e-12 in every column (every
    segment must move)."""
    still = np.all(np.abs(np.diff(waypoints, axis=0)) < 1e-12, axis=1)
    if still.any():
        i = int(np.argmax(still))
        raise InvalidProblem(f"waypoints {i} and {i + 1} are equal: every segment must move",
                             field=f"path.waypoints.{i + 1}", value=waypoints[i + 1].tolist(),
                             limit=f"different from path.waypoints.{i} by 1e-12 {unit} or more")


class JointPathOfS(Protocol):
    """A geometric path in joint space: anything with ``derivatives(s)``."""

    def derivatives(self, s, order: int = 3) -> tuple[np.ndarray, ...]:
        """(q, dq/ds, d2q/ds2, d3q/ds3) at (N,) values of s: (N, 3) arrays (rad, rad per unit
        s...); with ``order`` 2 the last may be None (not computed); with ``order`` 4, d4q/ds4
        after them."""


@dataclass(frozen=True, eq=False)
class StraightJointPath:
    """q(s) = start + s (end - start), joint angles in rad."""

    start: np.ndarray
    end: np.ndarray

    intervals = 1

    def derivatives(self, s, order: int = 3):
        s = np.asarray(s, dtype=float)[:, None]
        delta = np.asarray(self.end) - np.asarray(self.start)
        zeros = np.zeros((s.shape[0], 3))
        return ((np.asarray(self.start) + s * delta, np.broadcast_to(delta, zeros.shape), zeros,
                 zeros) + ((zeros,) if order >= 4 else ()))


@dataclass(frozen=True, eq=False)
class JointSplinePath:
    """A quintic spline (C4) through joint waypoints (M, 3) rad, M >= 3, s the cumulative chord
    length in joint space normalised to [0, 1], natural end conditions."""

    waypoints: np.ndarray

    def __post_init__(self) -> None:
        points = np.asarray(self.waypoints, dtype=float)
        chords = np.linalg.norm(np.diff(points, axis=0), axis=1)
        knots = np.concatenate([[0.0], np.cumsum(chords)]) / chords.sum()
        natural = [(3, np.zeros(3)), (4, np.zeros(3))]
        object.__setattr__(self, "knots", knots)
        object.__setattr__(self, "_spline", make_interp_spline(knots, points, k=5,
                                                               bc_type=(natural, natural)))

    @property
    def intervals(self) -> int:
        """Smooth pieces of the path: one per waypoint interval."""
        return len(self.waypoints) - 1

    def derivatives(self, s, order: int = 3):
        s = np.asarray(s, dtype=float)
        return tuple(self._spline(s, k) for k in range(max(order, 3) + 1))


def _shaped(value, shape):
    """``value`` broadcast to ``shape``: as it is when it has that shape already (most jet
    parts), which spares ``np.broadcast_to``'s overhead."""
    if isinstance(value, np.ndarray) and value.shape == shape:
        return value
    return np.broadcast_to(value, shape)


@lru_cache(maxsize=16)
def _inverse_kinematics_tape(machine: Machine) -> Tape:
    """The inverse kinematics' joint angles as functions of the tip pose (x, y, psi), traced
    once per machine (``jet_tape.py``)."""
    return trace(lambda x, y, psi: inverse_kinematics(machine, x, y, psi), 3)


@dataclass(frozen=True, eq=False)
class TipFollowingPath:
    """q(s) = inverse kinematics of ``tip_path.pose(s)`` on ``machine``'s elbow branch."""

    machine: Machine
    tip_path: object

    def __post_init__(self) -> None:
        s = np.linspace(0.0, 1.0, 3)
        q = np.stack(inverse_kinematics(self.machine, *self.tip_path.pose(s)), axis=-1)
        object.__setattr__(self, "_turns", whole_turns(self.machine, q)[1])

    @property
    def intervals(self) -> int:
        """Smooth pieces of the path: those of its tip path (one for a line or a parabola)."""
        return getattr(self.tip_path, "intervals", 1)

    def positions(self, s) -> np.ndarray:
        """q(s) alone, (N, 3) rad: cheaper than ``derivatives`` when no derivative is needed."""
        s = np.asarray(s, dtype=float)
        angles = inverse_kinematics(self.machine, *self.tip_path.pose(s))
        return np.stack([np.broadcast_to(a, s.shape) for a in angles], axis=-1) - self._turns

    def derivatives(self, s, order: int = 3):
        if np.ndim(s) == 1 and order <= 3:      # the inverse kinematics' jets, compiled
            n = np.shape(s)[0]
            pose = self.tip_path.pose(Jet.variable(np.asarray(s, dtype=float), order))
            packed = np.zeros((3, order + 1, n))
            for i, part in enumerate(pose):
                if isinstance(part, Jet):
                    for k, name in enumerate(("v", "d1", "d2", "d3")[:order + 1]):
                        packed[i, k] = getattr(part, name)
                else:               # a constant pose (a fixed bucket angle)
                    packed[i, 0] = part
            jets = _inverse_kinematics_tape(self.machine)(packed)
            parts = [np.ascontiguousarray(jets[:, k].T) for k in range(order + 1)]
            parts[0] = parts[0] - self._turns
            return tuple(parts) + ((None,) if order < 3 else ())
        jets = inverse_kinematics(self.machine, *self.tip_path.pose(Jet.variable(s, order)))
        names = ("v", "d1", "d2", "d3", "d4")[:order + 1]
        shape = np.shape(s)
        parts = [np.stack([_shaped(getattr(jet, name), shape) for jet in jets], axis=-1)
                 for name in names]
        parts[0] = parts[0] - self._turns
        return tuple(parts) + ((None,) if order < 3 else ())

    def check(self, field: str = "path", points: int = VALIDATION_POINTS) -> None:
        """Raise ``Unreachable`` naming the first point (x, y) of the path that cannot be reached
        and why: out of reach, outside a joint range, or a cylinder outside its stroke."""
        s = np.linspace(0.0, 1.0, points)
        pose = np.stack([np.broadcast_to(v, s.shape) for v in self.tip_path.pose(s)], axis=-1)
        reach = wrist_reach_error(self.machine, pose, field)
        if reach is not None:
            i = int(reach.field.rsplit(".", 1)[1])
            raise Unreachable(f"the path leaves the workspace at s = {s[i]:.4f}: {reach.message}",
                              field=field, value=pose[i, :2].tolist(), limit=reach.limit)
        exit = range_exit(self.machine, self)
        if exit is not None:
            where, j, q = exit
            x, y = (float(np.ravel(v)[0]) for v in self.tip_path.pose(np.array([where]))[:2])
            raise Unreachable(
                f"the path point ({x:.4f}, {y:.4f}) m at s = {where:.4f} needs the "
                f"{_outside(self.machine, j, q)}", field=field, value=[x, y],
                limit=self.machine.joint_limits[j].tolist())


def path_intervals(path) -> int:
    """Smooth pieces of a path (spline waypoint intervals; 1 for a line, a parabola)."""
    return getattr(path, "intervals", 1)


def range_exit(machine: Machine, path: JointPathOfS) -> tuple[float, int, np.ndarray] | None:
    """(s, joint, q there) of the first point of ``path`` outside a joint range (beyond the
    round-off ``ANGLE_ROUND_OFF``), or None. Exact: each joint's extrema along s are refined from
    a grid by root-finding on dq/ds (``planning.planners.peaks.peaks_of``), not only sampled."""
    from planning.planners.peaks import peaks_of     # planners build on paths

    low, high = machine.joint_limits[:, 0], machine.joint_limits[:, 1]
    points = max(RANGE_POINTS, RANGE_POINTS_PER_INTERVAL * path_intervals(path) + 1)

    def evaluate(s):
        q, qs = path.derivatives(s, order=2)[:2]
        return np.concatenate([q, -q], axis=1), np.concatenate([qs, -qs], axis=1)

    found = peaks_of(evaluate, [0.0, 1.0], points, floor=np.concatenate([high, -low]),
                     floor_only=True)
    over = found.value - np.concatenate([high, -low]) > ANGLE_ROUND_OFF
    if not over.any():
        return None
    # The first grid point outside, or (between grid points) the earliest refined extremum.
    s = np.linspace(0.0, 1.0, points)
    outside = first_outside(path.derivatives(s, order=2)[0], low, high, ANGLE_ROUND_OFF)
    where = s[outside[0]] if outside is not None else float(np.min(found.at[over]))
    q = path.derivatives(np.array([where]), order=2)[0][0]
    bad = np.nonzero((q < low - ANGLE_ROUND_OFF) | (q > high + ANGLE_ROUND_OFF))[0]
    j = int(bad[0]) if bad.size else int(np.nonzero(over)[0][0] % 3)
    return float(where), j, q


def _outside(machine: Machine, j: int, q: np.ndarray) -> str:
    """'boom at 1.2 rad, outside its range [...]: the boom cylinder would be ... m, outside its
    stroke [...] m' for joint j at the joint angles q (3,)."""
    low, high = machine.joint_limits[j]
    length = float(cylinder_lengths(machine, q[None])[0, j])
    cylinder = machine.cylinders[j]
    return (f"{JOINTS[j]} at {q[j]:.4f} rad, outside its range [{low:.4f}, {high:.4f}] rad: the "
            f"{JOINTS[j]} cylinder would be {length:.4f} m, outside its stroke "
            f"[{cylinder.min_length}, {cylinder.max_length}] m")


def checked_joint_path(machine: Machine, waypoints,
                       field: str = "path.waypoints") -> PreparedPath:
    """The joint path through ``waypoints`` (M, 3) rad (in range, validated by the caller),
    prepared for its request (never kept in a global cache): the straight line for two, the C4
    spline (``JointSplinePath``) for more, which may swing outside a joint range between
    waypoints: ``Unreachable`` names the first point outside."""
    waypoints = np.asarray(waypoints, dtype=float)
    key = path_key(machine, "joint", waypoints)
    if len(waypoints) == 2:
        return PreparedPath(machine, StraightJointPath(waypoints[0], waypoints[1]), None, key)
    path = JointSplinePath(waypoints)          # a box is convex: only a spline can leave it
    exit = range_exit(machine, path)
    if exit is not None:
        where, j, q = exit
        after = int(np.clip(np.searchsorted(path.knots, where, side="right") - 1, 0,
                            len(waypoints) - 2))
        raise Unreachable(
            f"the spline through the waypoints leaves a joint range between waypoints {after} "
            f"and {after + 1} (s = {where:.4f}): it needs the {_outside(machine, j, q)}; move "
            "those waypoints inward or add one where it overshoots", field=field,
            value=[float(v) for v in q], limit=machine.joint_limits[j].tolist())
    return PreparedPath(machine, path, None, key)


def straight_joint_path(machine: Machine, start, end) -> PreparedPath:
    """The straight joint path from ``start`` to ``end`` (rad, both in range), prepared for its
    request."""
    start, end = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    return PreparedPath(machine, StraightJointPath(start, end), None,
                        path_key(machine, "joint", np.stack([start, end])))


PREPARED_TIP_PATHS = ByteBoundedCache(PREPARED_PATH_BYTES)
"""Checked Cartesian paths by value, with what planners derived from them (``prepared``)."""


def checked_tip_following_path(machine: Machine, tip_path) -> PreparedPath:
    """``TipFollowingPath(machine, tip_path)`` after ``check()`` (which raises ``Unreachable``),
    prepared: the same path asked for again (a preset, a repeated request, an equal spline) is
    the same prepared path, with its rod coefficients and force terms, from
    ``PREPARED_TIP_PATHS``. Nothing is kept when the check fails."""
    key = path_key(machine, "tip", tip_path)

    def build() -> PreparedPath:
        path = TipFollowingPath(machine, tip_path)
        path.check()
        return PreparedPath(machine, path, tip_path, key)

    return PREPARED_TIP_PATHS.get(key, build)
