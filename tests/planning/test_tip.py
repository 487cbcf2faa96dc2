"""Tip forward and inverse kinematics against the pins placed by vector geometry."""

import numpy as np
import pytest

from planning.errors import Unreachable
from planning.kinematics.tip import joints_for_tip, tip_pose
from tests import oracles
from tests.planning.test_linkage import random_joints


def test_forward_kinematics_matches_the_tip_pin_placed_by_rotation(machine):
    q = random_joints(machine, 5000, seed=5)
    pose = tip_pose(machine, q)
    assert np.abs(pose[:, :2] - oracles.world_pins(machine, q)["tip"]).max() < 1e-12
    assert pose[:, 2] == pytest.approx(q.sum(axis=1))


def test_inverse_kinematics_recovers_the_joints(machine):
    q = random_joints(machine, 5000, seed=6)
    recovered = joints_for_tip(machine, tip_pose(machine, q))
    assert np.abs(recovered - q).max() < 1e-9


def test_inverse_kinematics_wraps_the_bucket_angle_by_whole_turns(machine):
    q = random_joints(machine, 50, seed=7)
    pose = tip_pose(machine, q)
    pose[:, 2] += 2 * np.pi
    assert np.abs(joints_for_tip(machine, pose) - q).max() < 1e-9


def test_out_of_reach_names_the_sample_and_the_reachable_radius(machine):
    pose = tip_pose(machine, random_joints(machine, 3, seed=8))
    pose[1, :2] = [9.0, 0.0]
    with pytest.raises(Unreachable) as info:
        joints_for_tip(machine, pose)
    assert info.value.field == "tip.1"
    l1, l2, _ = machine.segment_lengths
    assert info.value.limit == pytest.approx([l1 - l2, l1 + l2])


def test_reachable_point_outside_a_joint_range_is_refused(machine):
    q = np.array([[0.0, -0.2, 0.0]])   # stick folded out past its range end
    with pytest.raises(Unreachable) as info:
        joints_for_tip(machine, tip_pose(machine, q))
    assert "stick" in info.value.message and "range" in info.value.message
