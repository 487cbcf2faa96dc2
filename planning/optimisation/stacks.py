"""Derivative stacks of the cylinder lengths as CasADi functions, for the optimisers' rod rows.

The rod rows (``rod_rows.py``) need, at each knot, the first to fourth derivatives of each cylinder
length with respect to the one coordinate it depends on there: the joint angle (joint-space
problem) or the path parameter s (path problem). They are obtained by differentiating the library's
linkage (``casadi_cylinder_lengths``) with ``ca.jacobian`` and then eliminating common
subexpressions once: the bucket's four derivatives cost about 2,000 instructions instead of 8,600,
and the optimiser never differentiates through the linkage graph itself.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from functools import lru_cache

import casadi as ca

from planning.kinematics.cylinders import casadi_cylinder_lengths
from planning.machine.model import Machine

ORDERS = 4
"""Derivatives in a stack: 1st and 2nd for the rod rows, 3rd for their Jacobian, 4th for the
Hessian of the Lagrangian."""

BUILD_LOCK = threading.RLock()
"""Held while CasADi graphs are built: CasADi's symbolic core is not thread-safe."""


def _derivatives(values, coordinate, diagonal: bool) -> list:
    out = [values]
    for _ in range(ORDERS):
        jac = ca.jacobian(out[-1], coordinate)
        out.append(ca.diag(jac) if diagonal else jac)
    return out


@lru_cache(maxsize=8)
def cylinder_stack(machine: Machine) -> ca.Function:
    """``theta`` (3,) rad -> (3, 5) [L, dL/dth, ..., d4L/dth4]: row j is cylinder j against joint j.

    Each length depends on its own joint only, so every Jacobian is diagonal; m, m/rad, ...
    """
    with BUILD_LOCK:
        theta = ca.SX.sym("theta", 3)
        stack = ca.horzcat(*_derivatives(casadi_cylinder_lengths(machine, theta), theta, True))
        return ca.Function("cylinder_stack", [theta], [ca.cse(stack)], ["theta"], ["stack"])


PATH_CACHE_SIZE = 32
"""Paths whose stacks are kept (keyed by the path function object)."""


@dataclass(frozen=True)
class PathFunctions:
    """CasADi functions of (s, p) for one path, each also accepting a row of s values (1, M) and
    then returning M blocks side by side.

    ``path_stack`` (3, 4) [q, dq/ds, d2q/ds2, d3q/ds3] (rad), for the chain rule and the jerk;
    ``rod_stack`` (3, 5) [L, dL/ds, ..., d4L/ds4] (m) of L_j(q_j(s)), for the rod rows;
    ``path_values`` (3, 1) q, ``rod_motion`` (3, 3) [L, dL/ds, d2L/ds2]: the cheap parts, for
    checks on many points; ``jerk_stack`` (3, 5) [q, ..., d4q/ds4], for the jerk residuals and
    their hand-written Jacobian (one stack with the fourth derivative costs about 670
    instructions on a preset's path, against 1,000 for AD through ``path_stack`` per point).
    """

    path_stack: ca.Function
    rod_stack: ca.Function
    path_values: ca.Function
    rod_motion: ca.Function
    jerk_stack: ca.Function


@lru_cache(maxsize=PATH_CACHE_SIZE)
def path_stacks(machine: Machine, q_of_s, parameter_count: int) -> PathFunctions:
    """The functions of a path ``q_of_s(s)``, or ``q_of_s(s, p)`` when ``parameter_count`` > 0,
    returning the 3 joint angles (rad) as a CasADi expression."""
    with BUILD_LOCK:
        s = ca.SX.sym("s")
        p = ca.SX.sym("p", parameter_count)
        q = q_of_s(s, p) if parameter_count else q_of_s(s)
        q = ca.reshape(ca.vertcat(*[q[j] for j in range(3)]), 3, 1)
        path_derivatives = _derivatives(q, s, False)
        path = ca.horzcat(*path_derivatives[:4])
        rod = ca.horzcat(*_derivatives(casadi_cylinder_lengths(machine, q), s, False))

        def function(name, value):
            return ca.Function(name, [s, p], [ca.cse(value)], ["s", "p"], [name])

        return PathFunctions(function("path_stack", path), function("rod_stack", rod),
                             function("path_values", q), function("rod_motion", rod[:, :3]),
                             function("jerk_stack", ca.horzcat(*path_derivatives)))


@lru_cache(maxsize=PATH_CACHE_SIZE)
def compiled_path_stacks(machine: Machine, q_of_s, parameter_count: int) -> PathFunctions:
    """``path_stacks`` compiled to machine code (``compiled.compiled``: the same numbers, several
    times faster). A compiled function is called, not inlined, by the expressions built on it,
    and CasADi differentiates it only by finite differences: for formulations that take every
    derivative from the stacks themselves."""
    from planning.optimisation.compiled import compiled

    functions = path_stacks(machine, q_of_s, parameter_count)
    with BUILD_LOCK:
        return PathFunctions(*(compiled(getattr(functions, name))
                               for name in PathFunctions.__dataclass_fields__))
