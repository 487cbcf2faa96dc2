"""Frozen rows' repairs on a limit of our own: a V-shaped notch in the speed a path allows (as
the outlet chamber's row has where a full bucket is lowered), between two points of an NLP."""

import numpy as np

from planning.constraints.base import Rows
from planning.optimisation.frozen_rows import Anchor, FrozenRows


def notched(s):
    """Rows (M, 3): x <= 1 + 100 |s - 0.5| (the notch), x <= 50 + s, u <= 10 + s."""
    s = np.asarray(s, dtype=float)
    one, zero = np.ones_like(s), np.zeros_like(s)
    return Rows(np.stack([zero, zero, one], axis=1), np.stack([one, one, zero], axis=1),
                np.stack([1.0 + 100.0 * np.abs(s - 0.5), 50.0 + s, 10.0 + s], axis=1),
                ("notch", "flat", "acceleration"))


def held(frozen, point, u, x):
    """Whether the frozen rows of ``point`` hold at (u, x), its s at the frozen s0."""
    upper = frozen.upper(1.0).reshape(frozen.points, frozen.count)[point]
    return bool(np.all(frozen.values[0, point] * u + frozen.values[1, point] * x <= upper + 1e-12))


def test_a_breach_between_two_points_is_held_at_the_notch_by_both():
    """Two points either side of the notch keep x = 4 within their own rows (the notch allows 6
    there), while the motion between them passes the notch at x = 4 against 1. After the
    repair both points hold the notch's row as it is at s = 0.5: x <= 1 at each, so any motion
    whose x at the notch lies between the points' keeps it."""
    frozen = FrozenRows.of(notched, 2, rows=2)
    s, u, x = np.array([0.45, 0.55]), np.zeros(2), np.full(2, 4.0)
    frozen.freeze(s, u, x)
    assert held(frozen, 0, 0.0, 4.0) and held(frozen, 1, 0.0, 4.0)
    dense = np.linspace(0.45, 0.55, 101)
    assert frozen.repair(s, dense, np.zeros_like(dense), np.full_like(dense, 4.0))
    assert [(round(a.s, 12), a.row) for a in frozen.anchors] == [(0.5, 0)]
    frozen.freeze(s, u, x)
    for point in (0, 1):
        assert not held(frozen, point, 0.0, 1.01) and held(frozen, point, 0.0, 0.99)
    # the points moved by a later pass: the anchor stays at the notch, held by the new pair
    moved = np.array([0.48, 0.53])
    frozen.freeze(moved, u, x)
    assert not held(frozen, 0, 0.0, 1.01) and not held(frozen, 1, 0.0, 1.01)


def test_anchors_leave_a_point_its_nearest_own_row():
    """Three rows per point and three anchors around one point: two anchors and the point's
    nearest own row are held (the acceleration row, breached at the iterate), not three
    anchors and none of its own."""
    frozen = FrozenRows.of(notched, 2, rows=3)
    s, u, x = np.array([0.2, 0.8]), np.full(2, 20.0), np.full(2, 4.0)
    dense = np.array([0.4, 0.5, 0.6])
    frozen.freeze(s, u, x)
    frozen.repair(s, dense, np.zeros(3), np.full(3, 4.0))       # the notch at 0.5
    frozen.anchors += [Anchor(0.4, 0), Anchor(0.6, 0)]
    frozen.freeze(s, u, x)
    for point in (0, 1):
        assert not held(frozen, point, 10.5 + s[point], 0.0)    # its own acceleration row
        assert not held(frozen, point, 0.0, 1.01)               # the notch's anchor
