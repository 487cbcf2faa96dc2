"""The rigid-body plant as a Pinocchio model: a planar boom-stick-bucket chain of three revolute
joints about z.

Frames follow the project's conventions: the world (Pinocchio's universe) has its origin at the boom
foot pin O1, x horizontal away from the machine, y up, so gravity is ``(0, -9.81, 0)`` m/s^2.
Joint ``boom`` sits at O1, ``stick`` at O2 in the boom frame, ``bucket`` at O3 in the stick frame;
each body frame has x through its distal joint (boom O1->O2, stick O2->O3, bucket O3->tooth tip),
so the configuration ``q`` is exactly (theta2 from world x, theta3 from boom x, theta4 from stick
x) in rad, counter-clockwise positive. The operational frame ``tip`` is the tooth tip on the bucket.

Masses and inertias are the lumped bodies of ``bodies.py``. ``build_model(machine)`` is the
controller's nominal model; the plant passes a payload and mass scale factors to ``lumped_bodies``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pinocchio as pin

from planning.kinematics.cylinders import cylinder_derivatives
from planning.machine.model import JOINTS, Machine
from planning.simulation.bodies import LumpedBody, lumped_bodies

GRAVITY = 9.81
"""m/s^2, acting along -y of the world frame."""

TIP_FRAME = "tip"
"""Name of the tooth-tip frame (on the bucket, at ``pins.bucket.tip``)."""

PARENT_PINS = ((None, "O1"), ("boom", "O2"), ("stick", "O3"))
"""Where each joint sits: (parent body, pin) in the parent's frame; the boom's on the base."""


@dataclass(frozen=True)
class JointBounds:
    """Per-joint bounds stated in the model (3,) each: angle range (rad), and upper bounds of the
    joint torque (N m) and speed (rad/s) the cylinders can give: relief pressure on the piston
    area times the largest lever, and the rod speed limit over the smallest lever."""

    lower: np.ndarray
    upper: np.ndarray
    effort: np.ndarray
    velocity: np.ndarray


@lru_cache(maxsize=8)
def joint_bounds(machine: Machine) -> JointBounds:
    """The bounds written into the Pinocchio model and the URDF (not used by the dynamics);
    once per machine (frozen, hashed by identity), the arrays read-only."""
    grid = np.linspace(machine.joint_limits[:, 0], machine.joint_limits[:, 1], 501)
    _length, lever, _second = cylinder_derivatives(machine, grid)
    relief = machine.extras["relief_pressure_pa"]
    force = np.array([c.piston_area for c in machine.cylinders]) * relief
    bounds = JointBounds(machine.joint_limits[:, 0].copy(), machine.joint_limits[:, 1].copy(),
                         force * np.abs(lever).max(axis=0),
                         machine.max_speeds / np.abs(lever).min(axis=0))
    for array in (bounds.lower, bounds.upper, bounds.effort, bounds.velocity):
        array.setflags(write=False)
    return bounds


def joint_placements(machine: Machine) -> tuple[tuple[float, float], ...]:
    """(x, y) of each joint in its parent's frame (m): O1 in the world, O2 on the boom, O3 on the
    stick."""
    return tuple((0.0, 0.0) if body is None else tuple(machine.pins[body][pin_name])
                 for body, pin_name in PARENT_PINS)


def spatial_inertia(body: LumpedBody) -> pin.Inertia:
    """Pinocchio inertia of a lumped body: mass, centre of mass, 3x3 tensor about the centre."""
    return pin.Inertia(body.mass, np.array([body.com[0], body.com[1], 0.0]),
                       np.array(body.inertia))


def build_model(machine: Machine, bodies: tuple[LumpedBody, ...] | None = None,
                bounds: JointBounds | None = None) -> pin.Model:
    """The chain with the given lumped ``bodies`` (default: nominal, empty bucket); ``bounds``
    (default ``joint_bounds(machine)``) may be passed in when building several models."""
    bodies = bodies if bodies is not None else lumped_bodies(machine)
    bounds = bounds if bounds is not None else joint_bounds(machine)
    model = pin.Model()
    model.name = machine.id
    model.gravity = pin.Motion(np.array([0.0, -GRAVITY, 0.0]), np.zeros(3))
    parent, frame = 0, 0
    for j, (name, placement, body) in enumerate(zip(JOINTS, joint_placements(machine), bodies)):
        joint_placement = pin.SE3(np.eye(3), np.array([placement[0], placement[1], 0.0]))
        parent = model.addJoint(parent, pin.JointModelRZ(), joint_placement, name,
                                bounds.effort[j:j + 1], bounds.velocity[j:j + 1],
                                bounds.lower[j:j + 1], bounds.upper[j:j + 1])
        model.appendBodyToJoint(parent, spatial_inertia(body), pin.SE3.Identity())
        frame = model.addBodyFrame(name, parent, pin.SE3.Identity(), frame)
    tip = machine.pins["bucket"]["tip"]
    model.addFrame(pin.Frame(TIP_FRAME, parent, frame,
                             pin.SE3(np.eye(3), np.array([tip[0], tip[1], 0.0])),
                             pin.FrameType.OP_FRAME))
    return model


@lru_cache(maxsize=32)
def loaded_model(machine: Machine, payload_kg: float = 0.0,
                 scale: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> pin.Model:
    """``build_model`` of ``lumped_bodies(machine, payload_kg, scale)``, built once per machine,
    payload (kg) and mass scale (its users only read a model: do not change the one returned)."""
    return build_model(machine, lumped_bodies(machine, payload_kg, np.array(scale, dtype=float)),
                       joint_bounds(machine))
