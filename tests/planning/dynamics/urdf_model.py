"""Pinocchio's own model of the arm, read from the URDF: the dynamics tests' oracle."""

import numpy as np
import pinocchio as pin

from planning.simulation.urdf import urdf_path


def urdf_model(machine, payload_kg=0.0):
    """The URDF's model with gravity along -y, and ``payload_kg`` (kg) as a point inertia at the
    bucket's centre of mass (the data file's)."""
    model = pin.buildModelFromUrdf(str(urdf_path(machine)))
    model.gravity = pin.Motion(np.array([0.0, -9.81, 0.0]), np.zeros(3))
    if payload_kg:
        com = machine.bodies[2].com
        bucket = model.getJointId("bucket")
        model.inertias[bucket] = model.inertias[bucket] + pin.Inertia(
            payload_kg, np.array([com[0], com[1], 0.0]), np.zeros((3, 3)))
    return model
