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
the outlet chamber's tangent does where it meets the rod speed limit, a V-shaped notch in the
speed it allows), the breached row is *anchored* where the breach is (``repair``): taken at
that s, it is held as it is there by the two points on either side of it in every later pass,
wherever those points have moved, and the problem is solved again: a local slow-down, not a
stretch of the whole plan. (Lowering the bounds of the two points' own rows instead, tried
first, tied the tightening to the points, not to the breach: the next pass moved them, the
tightened rows sat elsewhere, and on the 0.3 m cut with 450 kg in soil I the passes did not
settle, the dense check stretching jerk_limited's plan 1.19x.) The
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
"""Most re-solves with rows anchored where a solution breached them between points."""
REPAIR_PER_INTERVAL = 32
"""Points per interval of a time law at which its frozen rows are checked between points: at 16
the outlet row's notch on ``paper-digging`` with 450 kg fell between them after an anchor moved
the breach, and the dense re-check stretched jerk_limited's plan 4.7 % (1.808 s; 1.717 s at
32)."""
REPAIR_ABOVE = 1.01
"""Breach ratio above which a breach between points is repaired: a smaller one costs the plan's
dense re-check's stretch less (its square root, under 0.5 %) than a re-solve costs time."""
REPAIR_EXTRA = 1e-2
"""Relative extra tightening of an anchor breached again, so the re-solved breach lands inside
its limit."""


@dataclass
class Anchor:
    """A row taken where a solution breached it between two points of the NLP: the row ``row``
    of ``rows_at`` at ``s``, held unchanged (no slope) at the two points around ``s`` of every
    later iterate, with ``keep`` of its bound."""

    s: float
    row: int
    keep: float = 1.0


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
    """(P, R): the share of its bound each frozen row keeps (an anchor's ``keep``; 1 for a
    point's own rows)."""
    anchors: list = field(init=False)
    """The ``Anchor`` rows the repairs found (``repair``), in s; ``reset`` forgets them."""

    def __post_init__(self) -> None:
        self.s0 = np.zeros(self.points)
        self.values = np.zeros((6, self.points, self.count))
        self.keep = np.ones((self.points, self.count))
        self.anchors = []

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

    def reset(self) -> None:
        """Forget the repairs' anchors (a new problem, or a new solve of the same)."""
        self.anchors = []

    def freeze(self, s: np.ndarray, u: np.ndarray, x: np.ndarray) -> None:
        """Take the rows and their slopes at the points' ``s`` (P,), each scaled by its bound:
        at each point the ``count`` rows nearest to their bounds at (u, x) (P,) = (s'', s'^2),
        the anchors' rows around it first (``repair``)."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
        n = s.size
        values = self._linearised(np.concatenate([s, [anchor.s for anchor in self.anchors]]))
        values, at_anchors = values[:, :n], values[:, n:]
        largest = np.max(np.abs(values[2]), axis=0, keepdims=True)
        floor = np.maximum(SCALE_FLOOR * largest, 1e-12)
        u, x = np.asarray(u, dtype=float), np.asarray(x, dtype=float)
        # nearness as the iterate's distance to each row in the (u, x) plane (the normals are
        # unit vectors at the point): relative to the bound, a row whose bound is small (the
        # outlet tangent's near its zero-speed load) looked far while it was about to bind
        nearness = values[0] * u[:, None] + values[1] * x[:, None] - values[2]
        keep = np.ones((n, values.shape[2]))
        floor = np.broadcast_to(floor, keep.shape)
        if self.anchors:
            extra, near, share, which = self._anchored(s, u, x, at_anchors)
            values = np.concatenate([values, extra], axis=2)
            nearness = np.concatenate([nearness, near], axis=1)
            keep = np.concatenate([keep, share], axis=1)
            rows = np.array([anchor.row for anchor in self.anchors])
            floor = np.concatenate([floor, floor[0, rows][which]], axis=1)
        chosen = nearest(np.concatenate([values, keep[None], floor[None]]), nearness,
                         self.count)
        self.s0 = s
        self.values = chosen[:6] / np.maximum(np.abs(chosen[2]), chosen[7])
        self.keep = chosen[6]

    def _linearised(self, s: np.ndarray) -> np.ndarray:
        """(6, M, R): a, b, bound and their slopes in s of every row at (M,) values of ``s``,
        each row divided by the length of its normal (a, b) there."""
        up, down = np.minimum(s + SLOPE_STEP, 1.0), np.maximum(s - SLOPE_STEP, 0.0)
        stacked = self.rows_at(np.concatenate([s, up, down]))
        # each row divided by the length of its normal (a, b) at the point's s (one factor per
        # point and row, so the slopes are the row's own): Ipopt then sees each row's slack as a
        # distance in the (u, x) plane, and the scale floor no longer shrinks the rows of a
        # limit whose raw coefficients span a thousandfold along the path (the outlet tangent's
        # near its zero-speed load), which Ipopt held only to its absolute tolerance
        m = s.size
        norm = np.hypot(stacked.a[:m], stacked.b[:m])
        norm = np.tile(np.where(norm > 0, norm, 1.0), (3, 1))
        a, b, bound = (np.split(part / norm, 3)
                       for part in (stacked.a, stacked.b, stacked.bound))
        up, down = (up - s)[:, None], (s - down)[:, None]

        def slope(values):
            ahead = np.where(up > 0, (values[1] - values[0]) / np.where(up > 0, up, 1.0), np.nan)
            behind = np.where(down > 0, (values[0] - values[2]) / np.where(down > 0, down, 1.0),
                              np.nan)
            ahead, behind = np.where(np.isnan(ahead), behind, ahead), np.where(
                np.isnan(behind), ahead, behind)
            limited = np.where(np.abs(ahead) < np.abs(behind), ahead, behind)
            return np.where(ahead * behind > 0, limited, 0.0)

        return np.stack([a[0], b[0], bound[0], slope(a), slope(b), slope(bound)])

    def _anchored(self, s, u, x, rows):
        """The anchors' rows (``rows``: ``_linearised`` at their s, (6, A, R)) as extra rows of
        the two points around each anchor, as they are at the anchor's s (no slope: held at the
        points on both sides, the row holds at the anchor wherever the motion's (u, x) there lies
        between the points'; a slope taken at a row's kink, where a breach between points sits,
        would not): (values (6, P, K), nearness (P, K), keep (P, K), the anchor of each
        (P, K)), K the most anchors around one point. Up to ``count - 1`` anchors per point, the
        nearest at its (u, x), are chosen before the point's own rows (they were breached), so
        that its nearest own row stays held; any others compete with the own rows by nearness;
        a missing one is never chosen."""
        rows = rows[:, np.arange(len(self.anchors)), [anchor.row for anchor in self.anchors]]
        order = np.argsort(s, kind="stable")
        after = np.clip(np.searchsorted(s[order], [anchor.s for anchor in self.anchors]),
                        0, s.size - 1)
        before = np.clip(after - 1, 0, s.size - 1)
        around = [[] for _ in range(s.size)]
        for k, (i, j) in enumerate(zip(order[before], order[after])):
            for point in {int(i), int(j)}:
                around[point].append(k)
        width = max(len(items) for items in around)
        values = np.zeros((6, s.size, width))
        values[2] = 1.0
        nearness = np.full((s.size, width), -np.inf)
        keep = np.ones((s.size, width))
        which = np.zeros((s.size, width), dtype=int)
        for point, items in enumerate(around):
            distance = rows[0, items] * u[point] + rows[1, items] * x[point] - rows[2, items]
            first = set(np.argsort(-distance, kind="stable")[:max(self.count - 1, 1)].tolist())
            for column, k in enumerate(items):
                values[:3, point, column] = rows[:3, k]
                nearness[point, column] = np.inf if column in first else distance[column]
                keep[point, column] = self.anchors[k].keep
                which[point, column] = k
        return values, nearness, keep, which

    def parameters(self) -> np.ndarray:
        """The solver parameters of the frozen rows: s0, then a, b, a_s, b_s, bound_s point by
        point (the bounds themselves are the rows' upper bounds, ``upper``)."""
        return np.concatenate([self.s0, *(self.values[i].ravel() for i in (0, 1, 3, 4, 5))])

    def upper(self, keep: float) -> np.ndarray:
        """(P R,) upper bounds of the rows: each bound times ``keep`` (1 - margin)."""
        bound = self.values[2]
        return (np.where(bound > 0, keep * self.keep, 1.0) * bound).ravel()

    def repair(self, points_s, s, u, x) -> bool:
        """Anchor the rows a solution breaches between its points: ``points_s`` (P,) the
        points' s at the solution, (s, u, x) (M,) each the solution's law on a dense grid. In
        each interval between two points with a breach of ratio r = (a u + b x) / bound over
        ``REPAIR_ABOVE`` somewhere, the worst point's breached rows become ``Anchor`` rows,
        held by the two points around their s in every later solve; an anchor breached again
        keeps 1 / r (and ``REPAIR_EXTRA``) less of its bound. True when something was
        anchored."""
        rows = self.rows_at(np.clip(np.asarray(s, dtype=float), 0.0, 1.0))
        value = rows.a * np.asarray(u)[:, None] + rows.b * np.asarray(x)[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(value > 0, value / np.maximum(rows.bound, 0.0), 0.0)
        ratio = np.nan_to_num(ratio, nan=np.inf, posinf=np.inf)
        worst = ratio.max(axis=1)
        if not np.any(worst > REPAIR_ABOVE):
            return False
        grid = np.sort(np.asarray(points_s, dtype=float))
        interval = np.searchsorted(grid, s)
        for gap in np.unique(interval[worst > REPAIR_ABOVE]):
            inside = np.flatnonzero(interval == gap)
            at = inside[np.argmax(worst[inside])]
            for row in np.flatnonzero(ratio[at] > REPAIR_ABOVE):
                self._anchor(float(s[at]), int(row), float(ratio[at, row]),
                             grid[max(gap - 1, 0)], grid[min(gap, grid.size - 1)])
        return True

    def _anchor(self, s: float, row: int, ratio: float, low: float, high: float) -> None:
        """A new anchor of ``row`` at ``s``, or, where one of that row lies between the same
        two points (``low``, ``high``: their s), that one tightened by the breach's ratio."""
        share = 1.0 / (min(ratio, 1e3) * (1.0 + REPAIR_EXTRA))
        for anchor in self.anchors:
            if anchor.row == row and low <= anchor.s <= high:
                anchor.keep *= share
                return
        self.anchors.append(Anchor(s, row))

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
