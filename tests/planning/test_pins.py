"""World pins: against vector geometry (circle intersection for C2) and the linkage's lengths."""

import numpy as np
import pytest

from planning.kinematics.cylinders import cylinder_lengths
from planning.kinematics.pins import world_pins
from planning.kinematics.tip import tip_pose
from tests import oracles


@pytest.fixture(scope="module")
def configurations(machine):
    rng = np.random.default_rng(7)
    low, high = machine.joint_limits[:, 0], machine.joint_limits[:, 1]
    q = rng.uniform(low, high, size=(2000, 3))
    return np.vstack([q, machine.joint_limits.T])  # and both corners of the range


def test_every_pin_matches_vector_geometry(machine, configurations):
    ours, reference = world_pins(machine, configurations), oracles.world_pins(machine,
                                                                               configurations)
    assert set(ours) == set(reference)
    for name in reference:
        np.testing.assert_allclose(ours[name], reference[name], atol=1e-12, err_msg=name)


def test_pins_reproduce_cylinder_lengths_rocker_link_and_tip(machine, configurations):
    p = world_pins(machine, configurations)
    lengths = np.stack([np.linalg.norm(p[b] - p[a], axis=1)
                        for a, b in (("A1", "A2"), ("B1", "B2"), ("C1", "C2"))], axis=1)
    np.testing.assert_allclose(lengths, cylinder_lengths(machine, configurations), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(p["C2"] - p["C3"], axis=1), machine.rocker,
                               atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(p["C2"] - p["C4"], axis=1), machine.link,
                               atol=1e-12)
    np.testing.assert_allclose(p["tip"], tip_pose(machine, configurations)[:, :2], atol=1e-12)
