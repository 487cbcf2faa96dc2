"""Where the tooth tip can be with the bucket held at one world angle: the reachable region.

The bucket angle psi = theta2 + theta3 + theta4 fixes theta4 once theta2 and theta3 are chosen,
so the joint set is the rectangle of the boom and stick ranges cut by the strip
psi - theta4_max <= theta2 + theta3 <= psi - theta4_min (shifted by whole turns, since psi and
psi + 2 pi are one pose): a convex polygon per turn, at most two here. The tip is the wrist O3
plus the fixed bucket vector l3 (cos psi, sin psi), and the wrist is a two-link arm on one elbow
branch (every stick angle strictly between -pi and 0), one-to-one in (theta2, theta3): each
polygon's boundary maps onto the boundary of its piece of the region. Joint limits are where the
cylinders reach their stroke ends, so the region is exactly the tips the strokes allow.
"""

from __future__ import annotations

import numpy as np

from planning.kinematics.tip import tip_pose
from planning.machine.model import Machine


def _clip(polygon: np.ndarray, normal: np.ndarray, offset: float) -> np.ndarray:
    """The part of a convex (N, 2) polygon where normal . p <= offset (Sutherland-Hodgman)."""
    out = []
    for a, b in zip(polygon, np.roll(polygon, -1, axis=0)):
        da, db = normal @ a - offset, normal @ b - offset
        if da <= 0:
            out.append(a)
        if da * db < 0:
            out.append(a + (b - a) * da / (da - db))
    return np.array(out).reshape(-1, 2)


def joint_polygons(machine: Machine, bucket_angle: float) -> list[np.ndarray]:
    """The convex (N, 2) polygons of (theta2, theta3), rad, that hold the bucket at
    ``bucket_angle`` (rad) with every joint in range: one per whole turn of theta4 that fits."""
    (b0, b1), (s0, s1), (k0, k1) = machine.joint_limits
    rectangle = np.array([[b0, s0], [b1, s0], [b1, s1], [b0, s1]])
    total = np.array([1.0, 1.0])
    polygons = []
    lowest, highest = b0 + s0, b1 + s1
    for turn in range(int(np.floor((lowest - bucket_angle + k0) / (2 * np.pi))) - 1,
                      int(np.ceil((highest - bucket_angle + k1) / (2 * np.pi))) + 2):
        psi = bucket_angle + 2 * np.pi * turn
        piece = _clip(_clip(rectangle, total, psi - k0), -total, -(psi - k1))
        if len(piece) >= 3:
            polygons.append(piece)
    return polygons


def tip_workspace(machine: Machine, bucket_angle: float,
                  points_per_edge: int = 40) -> list[np.ndarray]:
    """Closed (N, 2) outlines (x, y in m, world frame; the first point repeated last) of where
    the tooth tip can be with the bucket at world angle ``bucket_angle`` (rad) and every joint in
    its range; ``[]`` when nowhere. Each polygon edge in joint space is sampled at
    ``points_per_edge`` points, so the curved sides are polylines through exact boundary points.
    """
    outlines = []
    for polygon in joint_polygons(machine, bucket_angle):
        closed = np.vstack([polygon, polygon[:1]])
        u = np.linspace(0.0, 1.0, points_per_edge, endpoint=False)
        edges = [a + (b - a) * u[:, None] for a, b in zip(closed[:-1], closed[1:])]
        q23 = np.vstack([*edges, closed[:1]])
        q = np.column_stack([q23, bucket_angle - q23.sum(axis=1)])
        outlines.append(tip_pose(machine, q)[:, :2])
    return outlines
