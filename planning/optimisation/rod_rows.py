"""Rod speed, acceleration and pump-flow rows of an NLP, with exact hand-written derivatives.

At a knot, cylinder j's length is a function F_j(z_j) of one coordinate z_j that the decision
vector holds together with its first two time derivatives: the joint angle theta_j (joint-space
problem) or the path parameter s, shared by the three cylinders (path problem). With
F^(k) = d^k F_j / dz^k from a derivative stack (``stacks.py``), the knot quantities are

    rod speed         v_j = F' zd
    rod acceleration  a_j = F'' zd^2 + F' zdd

(for joints, ``dL/dtheta * thetadot`` and ``d2L/dtheta2 * thetadot^2 + dL/dtheta * thetaddot``).

Every row is a linear combination of knot quantities whose weights are constants or a constant
times one step-length variable h:

- at a knot: its three speeds and three accelerations, and, when the pump flow is limited, the 8
  flow rows sum_j C[k, j] v_j, one per sign pattern k (C[k, j] is the piston area of cylinder j if
  bit j of k is set, minus its annulus area otherwise), whose largest value is
  sum_j max(A_piston v_j, -A_annulus v_j), the oil the rods draw;
- at the middle of an interval of length h between two knots: the rod speed there by cubic
  Hermite interpolation, (v_left + v_right) / 2 + h (a_left - a_right) / 8 (the rod acceleration is
  the rod speed's time derivative), and its flow rows. With constant jerk, thetadot is a
  quadratic in time, so this is the rod speed itself up to the variation of F' inside the
  interval. Without these rows a plan that only has to respect its limits at the knots can, when
  time is what matters, let the rod speed bulge between them (the rod acceleration swinging from
  +limit to -limit inside each interval); with them a quadratic held at both ends and its middle
  has nowhere to bulge. The rod acceleration needs no such row: with constant jerk it is nearly
  linear inside an interval.

The derivatives are written out by hand from the stacks, so CasADi's automatic differentiation
never runs through the linkage: that graph would cost ~15,000 instructions per knot in the Hessian
against ~2,000 here. With mu_v, mu_a the summed row multipliers times weights on a knot's v_j and
a_j, the Hessian block over (z, zd, zdd) is

    (z, z)   mu_v F''' zd + mu_a (F'''' zd^2 + F''' zdd)
    (z, zd)  mu_v F'' + 2 mu_a F''' zd
    (z, zdd) mu_a F''
    (zd, zd) 2 mu_a F''

and a weight w h adds w lambda (dh/dx_h) times the gradient of the quantity to the row of x_h.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass

import casadi as ca
import numpy as np

FLOW_ROWS = 8


def flow_coefficients(piston_area, annulus_area) -> np.ndarray:
    """(8, 3) C: row k takes the piston area (m^2) of cylinder j if bit j of k is set, else minus
    its annulus area; max_k C[k] @ v is the pump flow (m^3/s) of rod velocities v (m/s)."""
    bits = (np.arange(FLOW_ROWS)[:, None] >> np.arange(3)) & 1
    return np.where(bits == 1, np.asarray(piston_area, dtype=float),
                    -np.asarray(annulus_area, dtype=float))


@dataclass(frozen=True)
class RodPoint:
    """A knot. ``stack`` (3, 5) SX: column k is d^k L_j / dz^k; the index tuples give the
    position in the decision vector of z_j, zd_j and zdd_j for cylinder j. ``rows`` False: the
    knot only serves its neighbouring midpoints (a boundary knot whose state is fixed)."""

    stack: ca.SX
    z: tuple[int, int, int]
    zd: tuple[int, int, int]
    zdd: tuple[int, int, int]
    rows: bool = True


@dataclass(frozen=True)
class RodMidpoint:
    """The middle of the interval between points ``left`` and ``right`` (indices into the point
    list), whose length is h = ``step_scale`` * x[``step``] (s)."""

    left: int
    right: int
    step: int
    step_scale: float


@dataclass(frozen=True)
class RodLayout:
    """Where the rod rows are: knots and interval middles, and whether flow rows are added."""

    points: list[RodPoint]
    midpoints: list[RodMidpoint]
    flow: np.ndarray | None = None      # (8, 3) from ``flow_coefficients``

    @property
    def point_rows(self) -> int:
        return 6 + (FLOW_ROWS if self.flow is not None else 0)

    @property
    def midpoint_rows(self) -> int:
        return 3 + (FLOW_ROWS if self.flow is not None else 0)

    @property
    def rows(self) -> int:
        """Rows: each knot with rows, then each midpoint."""
        return (self.point_rows * sum(point.rows for point in self.points)
                + self.midpoint_rows * len(self.midpoints))


@dataclass(frozen=True)
class RodRows:
    """``g`` rows, their ``jacobian`` (rows, nx) and the upper triangle of the Hessian (nx, nx)
    of ``lam' g``."""

    g: ca.SX
    jacobian: ca.SX
    hessian: ca.SX


def _sparse(entries: dict, rows: int, cols: int) -> ca.SX:
    if not entries:
        return ca.SX(rows, cols)
    keys = list(entries)
    return ca.SX.triplet([r for r, _ in keys], [c for _, c in keys],
                         ca.vertcat(*[entries[k] for k in keys]), rows, cols)


class _Quantity:
    """A knot's v_j or a_j: its value and its gradient entries {column: expression}."""

    def __init__(self, value, gradient: dict) -> None:
        self.value = value
        self.gradient = gradient


def _knot_quantities(point: RodPoint, x: ca.SX, j: int) -> tuple[_Quantity, _Quantity]:
    f1, f2, f3 = (point.stack[j, k] for k in range(1, 4))
    iz, izd, izdd = point.z[j], point.zd[j], point.zdd[j]
    zd, zdd = x[izd], x[izdd]
    speed = _Quantity(f1 * zd, {iz: f2 * zd, izd: f1})
    acceleration = _Quantity(f2 * zd * zd + f1 * zdd,
                             {iz: f3 * zd * zd + f2 * zdd, izd: 2 * f2 * zd, izdd: f1})
    return speed, acceleration


def rod_rows(layout: RodLayout, x: ca.SX, lam: ca.SX) -> RodRows:
    """The rows of ``layout``, their Jacobian in ``x`` and the Hessian of ``lam' g`` (upper)."""
    nx = x.shape[0]
    quantities = [[_knot_quantities(point, x, j) for j in range(3)] for point in layout.points]
    rows, jacobian = [], defaultdict(lambda: 0)
    multiplier = defaultdict(lambda: 0)     # (point, joint, 0 speed | 1 acceleration) -> mu
    cross = defaultdict(lambda: 0)          # (step column, point, joint, kind) -> coefficient

    def emit(terms) -> None:
        """One row: terms (constant weight, step weight, step column, (point, joint, kind))."""
        r = len(rows)
        value = 0
        for constant, per_step, column, key in terms:
            p, j, kind = key
            quantity = quantities[p][j][kind]
            weight = constant + (per_step * x[column] if per_step else 0)
            value += weight * quantity.value
            for col, derivative in quantity.gradient.items():
                jacobian[(r, col)] += weight * derivative
            multiplier[key] += lam[r] * weight
            if per_step:
                jacobian[(r, column)] += per_step * quantity.value
                cross[(column, *key)] += lam[r] * per_step
        rows.append(value)

    flow = layout.flow
    for p, point in enumerate(layout.points):
        if not point.rows:
            continue
        for kind in (0, 1):
            for j in range(3):
                emit([(1.0, 0.0, 0, (p, j, kind))])
        if flow is not None:
            for k in range(FLOW_ROWS):
                emit([(float(flow[k, j]), 0.0, 0, (p, j, 0)) for j in range(3)])
    for middle in layout.midpoints:
        c = middle.step_scale / 8.0

        def hermite(j, weight=1.0, middle=middle, c=c):
            return [(0.5 * weight, 0.0, 0, (middle.left, j, 0)),
                    (0.5 * weight, 0.0, 0, (middle.right, j, 0)),
                    (0.0, c * weight, middle.step, (middle.left, j, 1)),
                    (0.0, -c * weight, middle.step, (middle.right, j, 1))]

        for j in range(3):
            emit(hermite(j))
        if flow is not None:
            for k in range(FLOW_ROWS):
                emit([term for j in range(3) for term in hermite(j, float(flow[k, j]))])

    hessian = defaultdict(lambda: 0)

    def add_hessian(i: int, j: int, value) -> None:
        hessian[(min(i, j), max(i, j))] += value

    for p, point in enumerate(layout.points):
        for j in range(3):
            mu_v, mu_a = multiplier[(p, j, 0)], multiplier[(p, j, 1)]
            if isinstance(mu_v, int) and isinstance(mu_a, int):
                continue
            f2, f3, f4 = (point.stack[j, k] for k in range(2, 5))
            iz, izd, izdd = point.z[j], point.zd[j], point.zdd[j]
            zd, zdd = x[izd], x[izdd]
            add_hessian(iz, iz, mu_v * f3 * zd + mu_a * (f4 * zd * zd + f3 * zdd))
            add_hessian(iz, izd, mu_v * f2 + 2 * mu_a * f3 * zd)
            add_hessian(iz, izdd, mu_a * f2)
            add_hessian(izd, izd, 2 * mu_a * f2)
    for (column, p, j, kind), coefficient in cross.items():
        for col, derivative in quantities[p][j][kind].gradient.items():
            add_hessian(column, col, coefficient * derivative)
    return RodRows(ca.vertcat(*rows) if rows else ca.SX(0, 1), _sparse(jacobian, len(rows), nx),
                   _sparse(hessian, nx, nx))


def rod_bounds(limits, margin, knots: int, midpoints: int,
               flow: bool) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) bounds of the rows of a layout with ``knots`` knots with rows and
    ``midpoints`` midpoints: each limit times (1 - margin). ``margin`` is one number, or one per
    row of every knot ((knots, point rows): speeds, accelerations, then the flow rows).

    Speeds within [-max_retract_speed, max_extend_speed] (m/s), accelerations within
    +-max_acceleration (m/s^2), flow rows at most max_pump_flow (m^3/s).
    """
    pump = [(np.full(FLOW_ROWS, -np.inf), np.full(FLOW_ROWS, limits.max_pump_flow))] \
        if flow else []
    point = [(-limits.max_retract_speed, limits.max_extend_speed),
             (-limits.max_acceleration, limits.max_acceleration)] + pump
    middle = [point[0]] + pump
    margin = np.asarray(margin, dtype=float)
    bounds = []
    for side in (0, 1):
        at_point = np.concatenate([b[side] for b in point])
        at_middle = np.concatenate([b[side] for b in middle])
        keep = np.broadcast_to(1.0 - margin, (knots, at_point.size))
        bounds.append(np.concatenate([(keep * at_point).ravel(),
                                      np.tile((1.0 - margin.max()) * at_middle, midpoints)]))
    return tuple(bounds)
