"""Plans the simulation tests share: a digging-like and a levelling-like motion (quintic planner).

Digging: the tooth enters the ground ahead of the machine, cuts down to 0.5 m deep towards the
machine and curls out (like the paper's parabolic path). Levelling: the tooth runs 2 m along a
straight line 5 cm below the ground with the bucket angle held (joint waypoints by inverse
kinematics, so the quintic between them is close to, not exactly, the line).
"""

import numpy as np
import pytest

from planning.kinematics.tip import joints_for_tip
from planning.planners import plan
from planning.planners.problem import JointPath, PlanProblem, RodLimits


def quintic_through_tips(machine, poses):
    poses = np.array(poses, dtype=float)
    poses[:, 2] = np.radians(poses[:, 2])
    q = joints_for_tip(machine, poses)
    return plan(PlanProblem(machine, JointPath(q), RodLimits.of(machine)), "quintic")


@pytest.fixture(scope="session")
def digging(machine):
    return quintic_through_tips(machine, [(4.3, -0.9, -60), (3.6, -1.55, -95),
                                          (2.8, -1.6, -140), (2.3, -1.0, -190)])


@pytest.fixture(scope="session")
def levelling(machine):
    return quintic_through_tips(machine, [(x, -1.15, -80) for x in np.linspace(4.2, 2.2, 5)])


@pytest.fixture(scope="session")
def short_move(machine):
    """The README's rest-to-rest example, (0, -90, -60) to (20, -60, -20) degrees."""
    return plan(PlanProblem(machine, JointPath(np.radians([[0, -90, -60], [20, -60, -20]])),
                            RodLimits.of(machine)), "quintic")
