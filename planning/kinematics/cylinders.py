"""Cylinder space: lengths, rod displacements and their derivatives, and the inverse map.

``q`` is an (N, 3) array of joint angles (rad), columns boom, stick, bucket; each cylinder length
depends on its own joint only, so the Jacobian dL/dq is diagonal and is returned as (N, 3) arrays
of ``dL_j/dtheta_j`` (m/rad) and ``d2L_j/dtheta_j^2`` (m/rad^2). Derivatives are exact: forward-mode
differentiation (``jet.py``) of the one linkage implementation (``linkage.py``).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from planning.errors import Unreachable
from planning.kinematics.bounds import first_outside
from planning.kinematics import linkage
from planning.kinematics.jet_tape import Tape, trace, variables
from planning.kinematics.linkage import LinkageConstants
from planning.machine.model import JOINTS, Machine

def cylinder_lengths(machine: Machine, q) -> np.ndarray:
    """Cylinder lengths (m), shape of ``q`` ((..., 3) joint angles, rad)."""
    q = np.asarray(q, dtype=float)
    k = machine.linkage_constants
    return np.stack([f(k, q[..., j]) for j, f in enumerate(linkage.LENGTH_FUNCTIONS)], axis=-1)


def rod_displacements(machine: Machine, lengths) -> np.ndarray:
    """Rod displacement (m): length minus fully retracted length, per cylinder."""
    return np.asarray(lengths, dtype=float) - machine.min_lengths


def casadi_cylinder_lengths(machine: Machine, theta):
    """Cylinder lengths as a CasADi expression of a 3-vector ``theta`` (for the optimisers)."""
    import casadi as ca

    k = machine.linkage_constants
    return ca.vertcat(*[f(k, theta[j]) for j, f in enumerate(linkage.LENGTH_FUNCTIONS)])


@lru_cache(maxsize=16)
def _length_tape(constants: LinkageConstants) -> Tape:
    """The three cylinder lengths as functions of their joints, traced once per linkage."""
    return trace(lambda *q: tuple(f(constants, q[j])
                                  for j, f in enumerate(linkage.LENGTH_FUNCTIONS)), 3)


def length_jets(machine: Machine, q, order: int = 3) -> np.ndarray:
    """(3, order + 1, N): each cylinder's length (m) and its first ``order`` (2 or 3)
    derivatives with respect to its own joint (m/rad, m/rad^2, m/rad^3) at (N, 3) joint angles,
    exact (the linkage's jets, replayed compiled: ``jet_tape.py``)."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    return _length_tape(machine.linkage_constants)(variables(q, order))


def cylinder_derivatives(machine: Machine, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(L, dL/dtheta, d2L/dtheta2) for (N, 3) joint angles: each (N, 3), in m, m/rad, m/rad^2."""
    jets = length_jets(machine, q, order=2)
    return tuple(np.ascontiguousarray(jets[:, part].T) for part in range(3))


def cylinder_motion(machine: Machine, q, qd, qdd, derivatives=None):
    """Cylinder length, rate and acceleration from joint motion, by the chain rule.

    ``L' = (dL/dtheta) theta'`` and ``L'' = (d2L/dtheta2) theta'^2 + (dL/dtheta) theta''``.
    Returns three (N, 3) arrays in m, m/s, m/s^2. ``derivatives``: ``cylinder_derivatives(
    machine, q)``, if the caller has them.
    """
    lengths, first, second = derivatives or cylinder_derivatives(machine, q)
    return lengths, first * qd, second * qd**2 + first * qdd


@lru_cache(maxsize=8)
def _inverse_table(machine: Machine, points: int = 4001):
    """(joint grid (points, 3) rad, cylinder lengths there (points, 3) m): the inverse's start,
    kept per machine (a few machines: at most 8, about 200 kB each)."""
    grid = np.linspace(machine.joint_limits[:, 0], machine.joint_limits[:, 1], points)
    return grid, cylinder_lengths(machine, grid)


ROUND_OFF = 1e-12
"""m: lengths this close outside a stroke end count as at it (the limits are solved to ~1e-15)."""


def check_cylinder_lengths(machine: Machine, lengths, field: str = "cylinders",
                           rows: bool = False) -> None:
    """Raise ``Unreachable`` naming the first length outside its cylinder's stroke.

    The error's field is ``{field}.{cylinder}.{sample}``, or ``{field}.{waypoint}.{column}`` with
    ``rows`` (for lists of [L_boom, L_stick, L_bucket] rows such as waypoints).
    """
    lengths = np.atleast_2d(np.asarray(lengths, dtype=float))
    low, high = machine.min_lengths, machine.max_lengths
    outside = first_outside(lengths, low, high, ROUND_OFF)
    if outside is not None:
        i, j = outside
        value = float(lengths[i, j])
        raise Unreachable(
            f"{JOINTS[j]} cylinder length {value:.6f} m at {'waypoint' if rows else 'sample'} "
            f"{i} is outside its stroke [{low[j]:.4f}, {high[j]:.4f}] m",
            field=f"{field}.{i}.{j}" if rows else f"{field}.{JOINTS[j]}.{i}", value=value,
            limit=[float(low[j]), float(high[j])])


def joint_angles(machine: Machine, lengths, field: str = "cylinders",
                 rows: bool = False) -> np.ndarray:
    """Joint angles (rad) that give the (N, 3) cylinder lengths (m), to about 1e-12 rad; a length
    outside its stroke is named as ``check_cylinder_lengths`` names it.

    Each length is monotonic in its joint over the joint range (checked when the model loads), so
    a table lookup followed by Newton's method on the linkage equations converges.
    """
    lengths = np.atleast_2d(np.asarray(lengths, dtype=float))
    check_cylinder_lengths(machine, lengths, field, rows)
    grid, table = _inverse_table(machine)
    q = np.empty_like(lengths)
    for j in range(3):
        order = np.argsort(table[:, j])
        q[:, j] = np.interp(lengths[:, j], table[order, j], grid[order, j])
    low, high = machine.joint_limits[:, 0], machine.joint_limits[:, 1]
    for _ in range(30):
        value, slope, _second = cylinder_derivatives(machine, q)
        step = (value - lengths) / slope
        q = np.clip(q - step, low, high)
        if np.max(np.abs(step)) < 1e-13:
            break
    return q
