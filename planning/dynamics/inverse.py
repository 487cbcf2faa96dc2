"""Inverse dynamics of the planar boom-stick-bucket chain, vectorised over samples.

The bodies are the simulator's (``planning.simulation.bodies.lumped_bodies``: cylinders, rocker
and link lumped in, a payload as a point mass at the bucket's centre of mass), placed as its
Pinocchio model places them (``multibody.joint_placements``, revolute joints about z, gravity
along -y). Pinocchio's ``rnea`` takes one configuration per call; a plan needs thousands, so the
Newton-Euler recursion is written for (N, 3) arrays (compiled: ``newton_euler.py``). ``tests/planning/dynamics`` holds it to
``pinocchio.rnea`` on ``models/boreks2201.urdf`` and on the payload model.

Conventions: ``q`` (N, 3) rad, ``qd`` rad/s, ``qdd`` rad/s^2; torques (N, 3) N m, the torque each
joint's actuator must apply. Planar vectors are (..., 2) world x, y (m); the z cross product of
two planar vectors is ``a_x b_y - a_y b_x``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from planning.dynamics.newton_euler import chain_torques
from planning.machine.model import Machine


def _rotate(angle: np.ndarray, vector) -> np.ndarray:
    """``vector`` (2,) of a body frame turned by ``angle`` (N,): (N, 2) in the world."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * vector[0] - s * vector[1], s * vector[0] + c * vector[1]], axis=-1)


def _turn(omega: np.ndarray, r: np.ndarray) -> np.ndarray:
    """omega z x r for (N,) rates and (N, 2) vectors."""
    return np.stack([-omega * r[:, 1], omega * r[:, 0]], axis=-1)


@dataclass(frozen=True)
class ChainDynamics:
    """Mass (kg), centre of mass (m, body frame), inertia about it around z (kg m^2) of each
    body, (3,), (3, 2), (3,); joint placements (3, 2) (m, in the parent's frame); the tooth tip
    (2,) (m, bucket frame); gravity (m/s^2, along -y)."""

    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    placements: np.ndarray
    tip: np.ndarray
    gravity: float

    @classmethod
    def of(cls, machine: Machine, payload_kg: float = 0.0) -> "ChainDynamics":
        """The simulator's chain for ``machine`` with ``payload_kg`` in the bucket."""
        return _chain(machine, float(payload_kg))

    def frames(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(joint positions (N, 3, 2), absolute body angles (N, 3)) in the world, m and rad."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        angles = np.cumsum(q, axis=1)
        origins = np.zeros(q.shape[:1] + (3, 2))
        for i in range(1, 3):
            origins[:, i] = origins[:, i - 1] + _rotate(angles[:, i - 1], self.placements[i])
        return origins, angles

    def tip_position(self, q: np.ndarray) -> np.ndarray:
        """(N, 2) tooth tip in the world (m)."""
        origins, angles = self.frames(q)
        return origins[:, 2] + _rotate(angles[:, 2], self.tip)

    def tip_velocity(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """(N, 2) tooth tip velocity (m/s): J(q) qd."""
        origins, angles = self.frames(q)
        tip = origins[:, 2] + _rotate(angles[:, 2], self.tip)
        rates = np.cumsum(np.atleast_2d(qd), axis=1)
        velocity = np.zeros_like(tip)
        for i in range(3):
            step = (tip if i == 2 else origins[:, i + 1]) - origins[:, i]
            velocity += _turn(rates[:, i], step)
        return velocity

    def torques(self, q, qd, qdd, tip_force: np.ndarray | None = None) -> np.ndarray:
        """(N, 3) joint torques (N m) that give accelerations ``qdd`` at (q, qd) with gravity,
        balancing an external force ``tip_force`` (N, 2) (N, world) on the tooth tip:
        ``M(q) qdd + C(q, qd) qd + g(q) - J(q)^T tip_force``."""
        # the compiled signature takes writeable C arrays (a trajectory's are read-only)
        q, qd, qdd = (np.require(np.atleast_2d(v), float, ["C", "W"]) for v in (q, qd, qdd))
        with_tip = tip_force is not None
        tip_force = (np.require(tip_force, float, ["C", "W"]) if with_tip
                     else np.zeros((q.shape[0], 2)))
        return chain_torques(q, qd, qdd, tip_force, with_tip, self.mass, self.com,
                             self.inertia, self.placements, self.tip, float(self.gravity))


@lru_cache(maxsize=32)
def _chain(machine: Machine, payload_kg: float) -> ChainDynamics:
    from planning.simulation.bodies import lumped_bodies
    from planning.simulation.multibody import GRAVITY, joint_placements

    bodies = lumped_bodies(machine, payload_kg)
    return ChainDynamics(np.array([b.mass for b in bodies]),
                         np.array([b.com for b in bodies]),
                         np.array([b.inertia_zz for b in bodies]),
                         np.array(joint_placements(machine), dtype=float),
                         np.array(machine.pins["bucket"]["tip"], dtype=float), GRAVITY)
