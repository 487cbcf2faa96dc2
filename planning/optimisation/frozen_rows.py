"""The dynamic limits of ``planning.constraints`` as rows of an NLP whose path points move.

Each dynamic limit (cylinder force, valve capacity) is given by ``planning.constraints`` as rows
``a u + b x <= bound`` at points of a path, (u, x) = (s'', s'^2), with ``a``, ``b``, ``bound``
depending on s. In the optimisers' NLPs the points are the knots and interval middles of a time
law, and their s is itself a decision. The rows are therefore *frozen*: their coefficients and
their slopes in s are taken at the s of each point of the iterate the solve starts from, s0
(solver parameters and row bounds), and the NLP holds the first-order rows

    (a + a_s d) u + (b + b_s d) x <= bound + bound_s d,      d = s - s0,

exact to O(d^2). When the rows taken again at the solution's own s do not hold there, the
problem is solved again from the solution with the rows taken there (``PASSES`` at most). Where
they hold at the points but not between them (a row whose coefficients change sharply in s, as
the outlet chamber's tangent does where it meets the rod speed limit), the two points around
each breach keep that much less of their bounds (``repair``) and the problem is solved again:
a local slow-down, not a stretch of the whole plan. The
slopes are one-sided differences limited to the smaller of the two (zero where they disagree in
sign), so that a row that jumps (where a rod reverses, the friction and the valve's side change)
does not get a huge slope from the jump. The limits are never written here: ``rows_at`` is the
one definition, evaluated numerically; each row is scaled by its own bound so that Ipopt sees
values near 1. What the rows cannot see (between points, or a last pass that did not settle) is
the planners' exact dense re-check's, as before.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from planning.constraints.base import Rows

PASSES = 4
"""Most re-solves with the rows taken at the last solution's points."""
SCALE_FLOOR = 1e-3
"""Smallest row scale, as a fraction of the largest bound of the same row over the points."""
ROWS_PER_POINT = 3
"""Rows per point the NLP holds (of 18: force extending and retracting, the outlet pressure's
two, valve capacity and inlet speed, per cylinder): the nearest to their bounds at the iterate. Each row costs Ipopt's
linear algebra more than its evaluation (all 12 at every knot and middle: 2-3x the solve time of
a pass, the same plans on the presets); a row left out that binds is seen by the next pass, or
by the dense re-check."""
SLOPE_STEP = 1e-4
"""Step in s of the one-sided differences that give the rows' slopes."""
REPAIRS = 6
"""Most re-solves with the bounds of the points around a breach between points tightened."""
REPAIR_PER_INTERVAL = 16
"""Points per interval of a time law at which its frozen rows are checked between points."""
REPAIR_ABOVE = 1.01
"""Breach ratio above which a breach between points is repaired: a smaller one costs the plan's
dense re-check's stretch less (its square root, under 0.5 %) than a re-solve costs time."""
REPAIR_EXTRA = 1e-2
"""Relative extra tightening of a repair, so the re-solved breach lands inside its limit."""


@dataclass
class FrozenRows:
    """The rows of ``rows_at`` (s (P,) -> ``Rows`` (P, R)) frozen at P points of an NLP."""

    rows_at: Callable[[np.ndarray], Rows]
    points: int
    count: int
    """R: rows per point (fixed per set of limits: it is part of the solver's structure)."""
    s0: np.ndarray = field(init=False)
    values: np.ndarray = field(init=False)
    """(6, P, R): a, b, bound and their slopes in s, each row scaled by its bound."""

    keep: np.ndarray = field(init=False)
    """(P,): the share of its bounds each point keeps after the repairs (1: none)."""

    def __post_init__(self) -> None:
        self.s0 = np.zeros(self.points)
        self.values = np.zeros((6, self.points, self.count))
        self.keep = np.ones(self.points)

    @classmethod
    def of(cls, rows_at: Callable[[np.ndarray], Rows], points: int,
           rows: int = ROWS_PER_POINT) -> "FrozenRows":
        """``rows`` per point at most: the NLP holds, at each point, the rows nearest to their
        bounds at the iterate the rows are frozen at (``freeze``)."""
        return cls(rows_at, points, min(rows, rows_at(np.array([0.5])).a.shape[1]))

    @staticmethod
    def parameter_count(points: int, count: int) -> int:
        """Solver parameters of ``points`` points with ``count`` rows each."""
        return points + 5 * points * count

    def freeze(self, s: np.ndarray, u: np.ndarray, x: np.ndarray) -> None:
        """Take the rows and their slopes at the points' ``s`` (P,), each scaled by its bound:
        at each point the ``count`` rows nearest to their bounds at (u, x) (P,) = (s'', s'^2)."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
        stacked = self.rows_at(np.concatenate([s, np.minimum(s + SLOPE_STEP, 1.0),
                                               np.maximum(s - SLOPE_STEP, 0.0)]))
        # each row divided by the length of its normal (a, b) at the point's s (one factor per
        # point and row, so the slopes are the row's own): Ipopt then sees each row's slack as a
        # distance in the (u, x) plane, and the scale floor below no longer shrinks the rows of
        # a limit whose raw coefficients span a thousandfold along the path (the outlet
        # tangent's near its zero-speed load), which Ipopt held only to its absolute tolerance
        norm = np.hypot(*(np.split(part, 3)[0] for part in (stacked.a, stacked.b)))
        norm = np.tile(np.where(norm > 0, norm, 1.0), (3, 1))
        a, b, bound = (np.split(part / norm, 3)
                       for part in (stacked.a, stacked.b, stacked.bound))
        largest = np.max(np.abs(bound[0]), axis=0, keepdims=True)
        scale = np.maximum(np.abs(bound[0]), np.maximum(SCALE_FLOOR * largest, 1e-12))
        up = (np.minimum(s + SLOPE_STEP, 1.0) - s)[:, None]
        down = (s - np.maximum(s - SLOPE_STEP, 0.0))[:, None]

        def slope(values):
            ahead = np.where(up > 0, (values[1] - values[0]) / np.where(up > 0, up, 1.0), np.nan)
            behind = np.where(down > 0, (values[0] - values[2]) / np.where(down > 0, down, 1.0),
                              np.nan)
            ahead, behind = np.where(np.isnan(ahead), behind, ahead), np.where(
                np.isnan(behind), ahead, behind)
            limited = np.where(np.abs(ahead) < np.abs(behind), ahead, behind)
            return np.where(ahead * behind > 0, limited, 0.0)

        values = np.stack([a[0], b[0], bound[0], slope(a), slope(b), slope(bound)])
        # nearness as the iterate's distance to each row in the (u, x) plane (the normals are
        # unit vectors at the point): relative to the bound, a row whose bound is small (the
        # outlet tangent's near its zero-speed load) looked far while it was about to bind
        nearness = (values[0] * np.asarray(u)[:, None] + values[1] * np.asarray(x)[:, None]
                    - values[2])
        values = values / scale
        self.s0 = s
        self.values = nearest(values, nearness, self.count)

    def parameters(self) -> np.ndarray:
        """The solver parameters of the frozen rows: s0, then a, b, a_s, b_s, bound_s point by
        point (the bounds themselves are the rows' upper bounds, ``upper``)."""
        return np.concatenate([self.s0, *(self.values[i].ravel() for i in (0, 1, 3, 4, 5))])

    def upper(self, keep: float) -> np.ndarray:
        """(P R,) upper bounds of the rows: each bound times ``keep`` (1 - margin)."""
        bound = self.values[2]
        return (np.where(bound > 0, keep * self.keep[:, None], 1.0) * bound).ravel()

    def repair(self, points_s, s, u, x) -> bool:
        """Tighten the points around each breach of a row between the points: ``points_s``
        (P,) the points' s at the solution, (s, u, x) (M,) each the solution's law on a dense
        grid. Each breach of ratio r = (a u + b x) / bound > 1 lowers the share ``keep`` of the
        two points around it by r (and ``REPAIR_EXTRA``), when one is over ``REPAIR_ABOVE``. True
        when something was tightened."""
        rows = self.rows_at(np.clip(np.asarray(s, dtype=float), 0.0, 1.0))
        value = rows.a * np.asarray(u)[:, None] + rows.b * np.asarray(x)[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(value > 0, value / np.maximum(rows.bound, 0.0), 0.0)
        ratio = np.nan_to_num(ratio, nan=np.inf, posinf=np.inf).max(axis=1)
        breach = ratio > 1.0
        if not np.any(ratio > REPAIR_ABOVE):
            return False
        order = np.argsort(points_s, kind="stable")
        after = np.clip(np.searchsorted(points_s[order], s[breach]), 0, len(order) - 1)
        before = np.clip(after - 1, 0, len(order) - 1)
        share = 1.0 / (np.minimum(ratio[breach], 1e3) * (1.0 + REPAIR_EXTRA))
        for neighbour in (order[before], order[after]):
            np.minimum.at(self.keep, neighbour, self.keep[neighbour] * share)
        return True

    def holds(self, s, u, x) -> bool:
        """Whether every row taken at ``s`` holds at (u, x) (P,) each (within its limit; the
        solve held it within the margin at the frozen points)."""
        rows = self.rows_at(np.clip(np.asarray(s, dtype=float), 0.0, 1.0))
        value = rows.a * np.asarray(u)[:, None] + rows.b * np.asarray(x)[:, None]
        return bool(np.all(value <= rows.bound))


def symbolic_rows(parameters: ca.SX, points: list, count: int) -> ca.SX:
    """The frozen rows less their bounds as CasADi expressions: ``points`` [(s, s', s''), ...]
    (P) of the decision vector, ``parameters`` the slice ``FrozenRows.parameters`` fills;
    (P R,) rows, point by point."""
    p = len(points)
    size = p * count
    s0 = parameters[:p]
    a, b, a_s, b_s, bound_s = (parameters[p + i * size:p + (i + 1) * size] for i in range(5))
    rows = []
    for i, (s, sd, sdd) in enumerate(points):
        d = s - s0[i]
        x = sd * sd
        for r in range(count):
            k = i * count + r
            rows.append(a[k] * sdd + b[k] * x + d * (a_s[k] * sdd + b_s[k] * x - bound_s[k]))
    return ca.vertcat(*rows) if rows else ca.SX(0, 1)


def nearest(values: np.ndarray, nearness: np.ndarray, count: int) -> np.ndarray:
    """``values`` (K, P, R) reduced to the ``count`` rows per point of largest ``nearness``
    (P, R): (K, P, count)."""
    chosen = np.argsort(-nearness, axis=1, kind="stable")[:, :count]
    return np.take_along_axis(values, chosen[None], axis=2)


STATE_STEP = 1e-6
"""Relative step of the forward differences of the joint-space rows in the state."""


@dataclass
class FrozenJointRows:
    """The rows of ``rows_at`` ((q, qd, qdd) (P, 3) each -> ``Rows`` (P, R) at (u, x) = (0, 1),
    ``planning.constraints.motion_points``) frozen at P points of a joint-space NLP.

    In joint space the rod force is linear in qdd and quadratic in qd, with coefficients that
    depend on q: each row r(z) = b(z) - bound(z) <= 0, z = (q, qd, qdd) (9,), is held to first
    order about the frozen state, ``r(z0) + dr/dz (z - z0) <= 0`` (forward differences of the
    one definition), and re-frozen at the solution while it does not hold there exactly."""

    rows_at: Callable[[np.ndarray, np.ndarray, np.ndarray], Rows]
    points: int
    count: int
    gradient: np.ndarray = field(init=False)
    """(P, count, 9) dr/dz, scaled."""
    offset: np.ndarray = field(init=False)
    """(P, count): dr/dz z0 - r(z0), scaled: the rows' upper bounds."""
    bound: np.ndarray = field(init=False)
    """(P, count): the limits' bounds at z0, scaled (what the margin takes a share of)."""

    def __post_init__(self) -> None:
        self.gradient = np.zeros((self.points, self.count, 9))
        self.offset = np.zeros((self.points, self.count))
        self.bound = np.zeros((self.points, self.count))

    @classmethod
    def of(cls, rows_at, points: int, rows: int = ROWS_PER_POINT) -> "FrozenJointRows":
        z = np.zeros((1, 3))
        return cls(rows_at, points, min(rows, rows_at(z + 0.1, z, z).a.shape[1]))

    @staticmethod
    def parameter_count(points: int, count: int) -> int:
        return 9 * points * count

    def _residuals(self, q, qd, qdd) -> tuple[np.ndarray, np.ndarray]:
        rows = self.rows_at(q, qd, qdd)
        return rows.b - rows.bound, rows.bound

    def freeze(self, q, qd, qdd) -> None:
        """Take the rows and their gradients at the points' states (P, 3) each, each scaled by
        its bound: at each point the ``count`` rows nearest to their bounds there."""
        z = np.concatenate([q, qd, qdd], axis=1)          # (P, 9)
        p = z.shape[0]
        steps = STATE_STEP * np.maximum(np.abs(z), 1.0)
        w = np.repeat(z[None], 10, axis=0)                # z, then z + step e_i, i = 0..8
        w[1:, :, :] += np.eye(9)[:, None, :] * steps[None]
        w = w.reshape(-1, 9)
        residual, bounds = self._residuals(w[:, :3], w[:, 3:6], w[:, 6:])
        residual = residual.reshape(10, p, -1)
        base, bound = residual[0], bounds[:p]
        gradient = np.moveaxis((residual[1:] - base) / steps.T[:, :, None], 0, -1)  # (P, R, 9)
        largest = np.max(np.abs(bound), axis=0, keepdims=True)
        scale = np.maximum(np.abs(bound), np.maximum(SCALE_FLOOR * largest, 1e-12))
        offset = np.einsum("prk,pk->pr", gradient, z) - base
        stacked = np.concatenate([gradient / scale[..., None], (offset / scale)[..., None],
                                  (bound / scale)[..., None]], axis=-1)
        chosen = nearest(stacked.transpose(2, 0, 1), base / scale, self.count).transpose(1, 2, 0)
        self.gradient, self.offset, self.bound = (chosen[..., :9], chosen[..., 9],
                                                  chosen[..., 10])

    def parameters(self) -> np.ndarray:
        return self.gradient.ravel()

    def upper(self, keep: float) -> np.ndarray:
        """(P R,) upper bounds of the rows: the margin takes (1 - keep) of each bound."""
        return (self.offset - np.where(self.bound > 0, 1.0 - keep, 0.0) * self.bound).ravel()

    def holds(self, q, qd, qdd) -> bool:
        """Whether every row holds at the states (q, qd, qdd) (P, 3) each."""
        return bool(np.all(self._residuals(q, qd, qdd)[0] <= 0.0))


def symbolic_joint_rows(parameters: ca.SX, points: list, count: int) -> ca.SX:
    """The frozen joint-space rows dr/dz z as CasADi expressions: ``points`` [z, ...] (P) of
    (9,) expressions of the decision vector; (P R,) rows, point by point."""
    rows = []
    for i, z in enumerate(points):
        for r in range(count):
            k = 9 * (i * count + r)
            rows.append(ca.dot(parameters[k:k + 9], z))
    return ca.vertcat(*rows) if rows else ca.SX(0, 1)
