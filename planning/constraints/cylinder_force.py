"""Cylinder force within the main relief: the required net force (``planning.dynamics.rod_forces``)
at most ``FORCE_MARGIN`` x relief x piston area extending and x relief x annulus area retracting.

The margin leaves the controller a tenth of the relief force to correct what the plan does not
know (a stronger soil, mass errors). Along a path the force is linear in (u, x) but for two terms,
bounded from the safe side row by row:

- seal friction ``F_c tanh(v / v_s) + b v`` has the sign of the rod velocity v = c1 s' and
  magnitude at most ``F_c + b |v|``, and ``|v| <= (v^2 + w^2) / (2 w)`` for any w > 0 (equal at
  |v| = w): with w half the rod speed limit in that direction the row is linear in x and
  overstates the viscous force by at most b v_max / 4 anywhere in [0, v_max] (356 N on the boom,
  0.3 % of its relief force). A row that friction eases (extending, the retract row) counts none
  of it.
- the soil force's magnitude is between 0 and its full value (``PathForces.soil``): each row
  counts the part that makes it tighter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.constraints.base import PathPoints, RodMotion, Rows
from planning.constraints.compiled_rows import force_bound_terms, force_rows
from planning.machine.model import JOINTS

FORCE_MARGIN = 0.9
"""Largest planned force over the relief force in its direction, -."""
TANGENT_FRACTION = 0.5
"""Where the linear bound of the viscous friction touches it, as a fraction of the speed limit."""


@dataclass(frozen=True)
class ForceBound:
    """``a u + b x + c``, (M, 3) each: a linear bound of the required force (N)."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray


def force_bounds(points: PathPoints, circuit, limits) -> tuple[ForceBound, ForceBound]:
    """(upper, lower) linear bounds of the required force at the points (module docstring),
    computed once per points, circuit and limits (every dynamic limit's rows start from them)."""
    for (known_circuit, known_limits), bounds in points.known:
        if known_circuit is circuit and known_limits is limits:
            return bounds
    bounds = _force_bounds(points, circuit, limits)
    points.known.append(((circuit, limits), bounds))
    return bounds


def _force_bounds(points: PathPoints, circuit, limits) -> tuple[ForceBound, ForceBound]:
    """The bounds of the module docstring, compiled (``compiled_rows.force_bound_terms``)."""
    f = points.forces
    up_b, up_c, down_b, down_c = force_bound_terms(points.c1, f.quadratic, f.static, f.soil,
                                                   bound_terms(circuit, limits), points.own(),
                                                   points.friction_credit)
    return ForceBound(f.inertia, up_b, up_c), ForceBound(f.inertia, down_b, down_c)


def bound_terms(circuit, limits) -> np.ndarray:
    """(5, 3): the seal friction's viscous (N s/m) and Coulomb (N) terms, the rod speeds
    where its linear bound touches it extending and retracting (m/s), and the Coulomb term's
    smoothing speed (m/s): ``compiled_rows``' ``bound_terms``."""
    return np.array([circuit.viscous, circuit.coulomb,
                     TANGENT_FRACTION * limits.max_extend_speed,
                     TANGENT_FRACTION * limits.max_retract_speed,
                     np.broadcast_to(circuit.smoothing_speed, (3,))], dtype=float)


class CylinderForce:
    name = "cylinder force"

    def __init__(self, circuit, limits, margin: float = FORCE_MARGIN) -> None:
        self.circuit, self.limits = circuit, limits
        self.extend = margin * circuit.extend_force
        self.retract = margin * circuit.retract_force
        self.force_limits = np.array([self.extend, self.retract])   # (2, 3), N

    def rows(self, points: PathPoints) -> Rows:
        upper, lower = force_bounds(points, self.circuit, self.limits)
        a, b, bound = force_rows(points.c1, upper.a, upper.b, upper.c, lower.b, lower.c,
                                 self.force_limits)
        return Rows(a, b, bound,
                    tuple(f"{name} cylinder force {way}" for way in ("extending", "retracting")
                          for name in JOINTS),
                    np.tile(self.force_limits.ravel(), (points.c1.shape[0], 1)))

    def ratios(self, motion: RodMotion) -> np.ndarray:
        force = motion.force
        return np.where(force >= 0, force / self.extend, -force / self.retract)

    def describe(self, motion: RodMotion, sample: int, column: int) -> str:
        force = motion.force[sample, column]
        way, limit = ("extending", self.extend) if force >= 0 else ("retracting", self.retract)
        return (f"{JOINTS[column]} cylinder force {abs(force):.0f} N {way} against "
                f"{limit[column]:.0f} N")
