"""World positions of every pin of the arm, for drawing it and for checking the linkage.

Bodies are placed by the joint angles (boom about O1, stick about O2, bucket about O3); C2, the
joint of rocker, link and bucket-cylinder rod, is placed by the linkage's own rocker angle, so
the drawing shows exactly the geometry the cylinder lengths come from.
"""

from __future__ import annotations

import numpy as np

from planning.kinematics.linkage import rocker_angle
from planning.machine.loading import BODY_ORIGINS
from planning.machine.model import Machine

BODY_ORDER = ("base", "boom", "stick", "bucket")


def _rotate(angle: np.ndarray, point) -> np.ndarray:
    """(N, 2) points: ``point`` (2,) rotated counter-clockwise by ``angle`` (N,) rad."""
    c, s = np.cos(angle), np.sin(angle)
    x, y = float(point[0]), float(point[1])
    return np.stack([c * x - s * y, s * x + c * y], axis=1)


def world_pins(machine: Machine, q) -> dict[str, np.ndarray]:
    """Pin name -> (N, 2) world positions (m) for (N, 3) joint angles (rad).

    Names are the model's pins (O1, A1, A2, B1, O2, B2, C1, C3, O3, C4, tip) plus C2. World frame:
    origin at O1, x away from the machine, y up.
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    n = q.shape[0]
    frame_angles = {"base": np.zeros(n), "boom": q[:, 0], "stick": q[:, 0] + q[:, 1],
                    "bucket": q[:, 0] + q[:, 1] + q[:, 2]}
    points: dict[str, np.ndarray] = {}
    for body in BODY_ORDER:  # each body hangs from a pin of the one before: O1, O2, O3
        origin = points[BODY_ORIGINS[body]] if body in BODY_ORIGINS else np.zeros((n, 2))
        for name, pin in machine.pins[body].items():
            points[name] = origin + _rotate(frame_angles[body], pin)
    c3, o3 = points["C3"], points["O3"]
    to_o3 = np.arctan2(o3[:, 1] - c3[:, 1], o3[:, 0] - c3[:, 0])
    rocker = to_o3 + rocker_angle(machine.linkage_constants, q[:, 2])
    points["C2"] = c3 + machine.rocker * np.stack([np.cos(rocker), np.sin(rocker)], axis=1)
    return points
