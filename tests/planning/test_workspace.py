"""The reachable tip region at a fixed bucket angle against brute force: random joint angles in
range land inside it (by plain vector geometry), and points well inside are reachable by inverse
kinematics while points well outside are not."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.path import Path

from planning.errors import Unreachable
from planning.kinematics.tip import joints_for_tip
from planning.kinematics.workspace import tip_workspace
from tests import oracles

ANGLES = [-2.4435, -1.9199, -3.1416, 0.5, 3.0]


def _distance_to(outline: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Distance (m) from each (M, 2) point to the closed polyline ``outline``."""
    a, b = outline[:-1], outline[1:]
    ab = b - a
    u = np.clip(((points[:, None] - a) * ab).sum(-1) / (ab * ab).sum(-1).clip(1e-30), 0, 1)
    return np.linalg.norm(points[:, None] - (a + u[..., None] * ab), axis=-1).min(axis=1)


def _inside(outlines, points: np.ndarray) -> np.ndarray:
    return np.any([Path(o).contains_points(points) for o in outlines], axis=0)


@pytest.mark.parametrize("psi", ANGLES)
def test_every_tip_of_joints_in_range_is_inside(machine, psi):
    rng = np.random.default_rng(7)
    (b0, b1), (s0, s1), (k0, k1) = machine.joint_limits
    q = np.column_stack([rng.uniform(b0, b1, 40000), rng.uniform(s0, s1, 40000)])
    theta4 = psi - q.sum(axis=1)
    theta4 -= 2 * np.pi * np.round((theta4 - (k0 + k1) / 2) / (2 * np.pi))
    keep = (theta4 >= k0) & (theta4 <= k1)
    assert keep.sum() > 1000
    q = np.column_stack([q[keep], theta4[keep]])
    tips = oracles.world_pins(machine, q)["tip"]
    outlines = tip_workspace(machine, psi)
    near = np.min([_distance_to(o, tips) for o in outlines], axis=0) < 2e-3
    assert np.all(_inside(outlines, tips) | near)


@pytest.mark.parametrize("psi", ANGLES)
def test_points_inside_are_reachable_and_outside_are_not(machine, psi):
    outlines = tip_workspace(machine, psi)
    every = np.vstack(outlines)
    rng = np.random.default_rng(11)
    points = rng.uniform(every.min(axis=0) - 0.5, every.max(axis=0) + 0.5, (1500, 2))
    margin = np.min([_distance_to(o, points) for o in outlines], axis=0)
    inside = _inside(outlines, points)
    checked = 0
    for point, is_inside in zip(points[margin > 0.02], inside[margin > 0.02]):
        try:
            joints_for_tip(machine, [[point[0], point[1], psi]])
            reachable = True
        except Unreachable:
            reachable = False
        assert reachable == is_inside, (point, psi)
        checked += 1
    assert checked > 1000 and inside[margin > 0.02].sum() > 20


def test_a_bucket_angle_and_a_whole_turn_more_are_the_same_region(machine):
    a, b = tip_workspace(machine, -2.4435), tip_workspace(machine, -2.4435 + 2 * np.pi)
    assert len(a) == len(b) == 1
    np.testing.assert_allclose(a[0], b[0], atol=1e-12)
