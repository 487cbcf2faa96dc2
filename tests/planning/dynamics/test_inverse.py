"""The vectorised inverse dynamics against Pinocchio's RNEA on the committed URDF."""

import numpy as np
import pinocchio as pin

from planning.dynamics.inverse import ChainDynamics
from tests.planning.dynamics.urdf_model import urdf_model



def _random_states(machine, count, seed):
    rng = np.random.default_rng(seed)
    low, high = machine.joint_limits[:, 0], machine.joint_limits[:, 1]
    return (rng.uniform(low, high, (count, 3)), rng.uniform(-1.0, 1.0, (count, 3)),
            rng.uniform(-3.0, 3.0, (count, 3)))


def test_torques_match_rnea_at_random_poses_and_rates(machine):
    for payload in (0.0, 450.0):
        model = urdf_model(machine, payload)
        data = model.createData()
        q, qd, qdd = _random_states(machine, 200, seed=int(payload))
        ours = ChainDynamics.of(machine, payload).torques(q, qd, qdd)
        theirs = np.array([pin.rnea(model, data, *state) for state in zip(q, qd, qdd)])
        assert np.abs(ours - theirs).max() <= 1e-9 * np.abs(theirs).max(), payload


def test_tip_force_enters_as_jacobian_transpose(machine):
    model = urdf_model(machine)
    data = model.createData()
    frame = model.getFrameId("tip")
    q, qd, qdd = _random_states(machine, 50, seed=7)
    force = np.random.default_rng(8).uniform(-2e4, 2e4, (50, 2))
    ours = ChainDynamics.of(machine).torques(q, qd, qdd, force)
    for i in range(50):
        jacobian = pin.computeFrameJacobian(model, data, q[i], frame,
                                            pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        expected = pin.rnea(model, data, q[i], qd[i], qdd[i]) - jacobian[:2].T @ force[i]
        assert np.allclose(ours[i], expected, rtol=1e-9, atol=1e-6)
        pin.forwardKinematics(model, data, q[i], qd[i])
        pin.updateFramePlacements(model, data)
        tip = data.oMf[frame].translation[:2]
        assert np.allclose(ChainDynamics.of(machine).tip_position(q[i:i + 1])[0], tip, atol=1e-12)
        velocity = pin.getFrameVelocity(model, data, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        assert np.allclose(ChainDynamics.of(machine).tip_velocity(q[i:i + 1], qd[i:i + 1])[0],
                           velocity.linear[:2], atol=1e-12)
