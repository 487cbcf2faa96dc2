"""Cylinder length against joint angle as a dense piecewise-quintic table, for per-step use.

The simulation needs each cylinder's length ``L_j`` (m) and lever ``dL_j/dtheta_j`` (m/rad) at
every plant step; one call of the exact chain (``planning.kinematics.cylinders
.cylinder_derivatives``, jets through equations (1)-(17)) costs tens of microseconds, so this module
samples it once per machine and interpolates:

- knots every ``step`` rad over each joint range widened by ``MARGIN`` on both sides, holding the
  exact ``L``, ``dL/dtheta`` and ``d2L/dtheta2`` of the one linkage implementation;
- between knots, the quintic Hermite interpolant of those three values (C2 across knots). Its
  derivative is the lever, so the virtual work of a cylinder force ``F dL`` and the chamber volume
  change ``A dL`` come from one consistent function of the angle.

With the default 700 intervals per joint (3.3e-3 to 4.2e-3 rad) the interpolant agrees with the
exact chain to about 4e-14 m in length, 6e-13 m/rad in lever and 5e-10 m/rad^2 in its second
derivative (measured on 200,000 random angles; the tests hold all three to 1e-9). Finer is not
better: the power-form coefficients lose digits as 1/step^2 in the second derivative (2,000
intervals give 5e-9 m/rad^2). Each interval's
coefficients are stored in power form as plain Python floats, so an evaluation is a few float
operations with no numpy call.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import numpy as np

from planning.kinematics.cylinders import cylinder_derivatives
from planning.machine.model import Machine
from planning.simulation.kernel import table_levers

MARGIN = 0.08
"""rad: the table reaches this far past each joint limit (the rods' stroke ends), so that a state
slightly past a stroke end is still evaluated; beyond it the simulation reports divergence."""

INTERVALS = 700
"""Intervals per joint."""


@dataclass(frozen=True)
class JointTable:
    """One joint's table: ``start`` (rad), interval ``step`` (rad), ``coefficients[i]`` for the
    interval from ``start + i step``: (c0..c5 of L in powers of the offset s (rad), then
    c1, 2 c2, 3 c3, 4 c4, 5 c5 of dL/dtheta)."""

    start: float
    step: float
    coefficients: tuple[tuple[float, ...], ...]
    array: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        array = np.array(self.coefficients, dtype=float)
        array.setflags(write=False)
        object.__setattr__(self, "array", array)

    @property
    def stop(self) -> float:
        """Last knot (rad)."""
        return self.start + self.step * len(self.coefficients)

    def evaluate(self, theta) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised (L m, dL/dtheta m/rad, d2L/dtheta2 m/rad^2) at angles ``theta`` (rad)."""
        theta = np.asarray(theta, dtype=float)
        table = self.array
        i = np.clip(((theta - self.start) / self.step).astype(int), 0, len(table) - 1)
        s = theta - (self.start + i * self.step)
        c = table[i]
        value = c[..., 0] + s * (c[..., 1] + s * (c[..., 2] + s * (c[..., 3] + s * (
            c[..., 4] + s * c[..., 5]))))
        first = c[..., 6] + s * (c[..., 7] + s * (c[..., 8] + s * (c[..., 9] + s * c[..., 10])))
        second = c[..., 7] + s * (2 * c[..., 8] + s * (3 * c[..., 9] + s * 4 * c[..., 10]))
        return value, first, second


@dataclass(frozen=True)
class LinkageTable:
    """Tables for boom, stick and bucket, in that order."""

    joints: tuple[JointTable, JointTable, JointTable]

    def levers(self, q) -> tuple[np.ndarray, np.ndarray]:
        """(L m, dL/dtheta m/rad), each (M, 3), at (M, 3) joint angles (rad): ``evaluate``'s
        first two, by the compiled lookup the plant's step uses (the same pieces)."""
        tables, heads = self.stacked
        return table_levers(tables, heads, np.ascontiguousarray(q, dtype=float))

    @cached_property
    def stacked(self) -> tuple[np.ndarray, np.ndarray]:
        """(coefficients (3, intervals, 11), heads (3, 3): start, 1/step, step) for compiled
        code (``kernel.table_lever``); all joints have the same number of intervals."""
        return (np.stack([t.array for t in self.joints]),
                np.array([(t.start, 1.0 / t.step, t.step) for t in self.joints]))

    def evaluate(self, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(L, dL/dtheta, d2L/dtheta2) for (..., 3) joint angles, each (..., 3)."""
        q = np.asarray(q, dtype=float)
        parts = [table.evaluate(q[..., j]) for j, table in enumerate(self.joints)]
        return tuple(np.stack([p[k] for p in parts], axis=-1) for k in range(3))


def hermite_coefficients(h: float, f0, d0, s0, f1, d1, s1) -> np.ndarray:
    """(M, 6) power-form coefficients of the quintics matching value ``f``, first derivative ``d``
    and second derivative ``s`` at both ends of intervals of width ``h``."""
    c0, c1, c2 = f0, d0, s0 / 2.0
    r0 = f1 - (c0 + c1 * h + c2 * h * h)
    r1 = d1 - (c1 + 2.0 * c2 * h)
    r2 = s1 - 2.0 * c2
    c3 = (10.0 * r0 - 4.0 * r1 * h + 0.5 * r2 * h * h) / h**3
    c4 = (-15.0 * r0 + 7.0 * r1 * h - r2 * h * h) / h**4
    c5 = (6.0 * r0 - 3.0 * r1 * h + 0.5 * r2 * h * h) / h**5
    return np.stack([c0, c1, c2, c3, c4, c5], axis=-1)


def build_linkage_table(machine: Machine, intervals: int = INTERVALS) -> LinkageTable:
    """Sample the exact chain at ``intervals + 1`` knots per joint and fit the quintic pieces."""
    low = machine.joint_limits[:, 0] - MARGIN
    high = machine.joint_limits[:, 1] + MARGIN
    knots = np.linspace(low, high, intervals + 1)
    value, first, second = cylinder_derivatives(machine, knots)
    tables = []
    for j in range(3):
        h = float(knots[1, j] - knots[0, j])
        c = hermite_coefficients(h, value[:-1, j], first[:-1, j], second[:-1, j],
                                 value[1:, j], first[1:, j], second[1:, j])
        derivative = c[:, 1:] * np.arange(1, 6)
        rows = np.concatenate([c, derivative], axis=1)
        tables.append(JointTable(float(knots[0, j]), h, tuple(map(tuple, rows.tolist()))))
    return LinkageTable(tuple(tables))


@lru_cache(maxsize=8)
def linkage_table(machine: Machine) -> LinkageTable:
    """The machine's table, built once per machine (machines are frozen and hashed by identity)."""
    return build_linkage_table(machine)
