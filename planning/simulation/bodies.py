"""The three moving rigid bodies of the plant, with the cylinders and the bucket linkage lumped in.

``Machine.bodies`` gives each link's own mass (kg), centre of mass (m, body frame) and inertia
about that centre around z (kg m^2). The cylinders, the rocker and the link are not bodies of the
serial chain, so their masses are lumped onto the links as point masses at pins:

- each cylinder is split in half, one half at each of its two pins (a point mass there). A half at
  a base pin (A1, the boom cylinder's foot) sits on the fixed base and drops out of the dynamics;
- the bucket cylinder's rod end C2 belongs to no link (it rides on the rocker), and the rocker and
  link (``machine.extras["rocker_and_link_mass_kg"]``) span C3 -> C2 -> C4. Everything at or
  between them (the rocker-and-link mass plus the bucket cylinder's rod-end half) is split
  equally between the rocker pivot C3 (stick) and the link pin C4 (bucket).

A point mass adds no inertia about its own centre; the composite centre of mass and the inertia
about it follow from the parallel-axis theorem (``combine``). The cylinders' own rotation about
their pins is neglected (their inertia about the pin line is small next to the links').

Planar dynamics only see the z inertia. The 3x3 tensor a Pinocchio or URDF model needs is built
as for a thin lamina in the x-y plane: each link's own ``Ixx = Iyy = Izz / 2`` (an assumption that
no planar result depends on), point masses at their exact offsets.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from planning.errors import InvalidProblem
from planning.machine.model import JOINTS, Machine


@dataclass(frozen=True)
class PointMass:
    """A lumped mass (kg) at a point (m) of a body frame, with what it stands for."""

    label: str
    mass: float
    point: tuple[float, float]


@dataclass(frozen=True)
class LumpedBody:
    """A link with everything lumped onto it: mass (kg), centre of mass (m, body frame, z = 0) and
    the 3x3 inertia tensor about the centre of mass (kg m^2), as nested tuples."""

    name: str
    mass: float
    com: tuple[float, float]
    inertia: tuple[tuple[float, float, float], ...]
    parts: tuple[PointMass, ...]

    @property
    def inertia_zz(self) -> float:
        """Inertia about the centre of mass around z (kg m^2), the one planar motion sees."""
        return self.inertia[2][2]


def lamina_inertia(izz: float) -> np.ndarray:
    """3x3 inertia of a thin planar body with ``izz`` about z: ``Ixx = Iyy = izz / 2``."""
    return np.diag([izz / 2.0, izz / 2.0, izz])


def combine(name: str, mass: float, com, inertia: np.ndarray, parts) -> LumpedBody:
    """A body (``mass``, ``com``, 3x3 ``inertia`` about ``com``) plus point masses ``parts``.

    Parallel-axis theorem: the inertia about the composite centre ``c`` is the sum over the pieces
    of their own inertia plus ``m (|d|^2 E - d d^T)`` with ``d`` the piece's offset from ``c``.
    """
    pieces = [(float(mass), np.array([com[0], com[1], 0.0]), np.asarray(inertia, dtype=float))]
    pieces += [(p.mass, np.array([p.point[0], p.point[1], 0.0]), np.zeros((3, 3)))
               for p in parts if p.mass > 0.0]
    total = sum(m for m, _c, _i in pieces)
    centre = sum(m * c for m, c, _i in pieces) / total
    tensor = np.zeros((3, 3))
    for m, c, own in pieces:
        d = c - centre
        tensor += own + m * (d @ d * np.eye(3) - np.outer(d, d))
    return LumpedBody(name, float(total), (float(centre[0]), float(centre[1])),
                      tuple(tuple(float(v) for v in row) for row in tensor), tuple(parts))


def lumped_bodies(machine: Machine, payload_kg: float = 0.0, mass_scale=(1.0, 1.0, 1.0),
                  payload_point: tuple[float, float] | None = None) -> tuple[LumpedBody, ...]:
    """Boom, stick and bucket with cylinders, rocker, link and an optional payload lumped in.

    ``mass_scale`` (3,) multiplies each lumped link's mass and inertia (centre of mass unchanged):
    the plant's model error against the controller's nominal model. ``payload_kg`` (soil in the
    bucket) is a point mass on the bucket at ``payload_point`` (m, bucket frame), by default the
    empty bucket's own centre of mass, added after scaling.
    """
    if payload_kg < 0 or not np.isfinite(payload_kg):
        raise InvalidProblem(f"payload {payload_kg} kg must be finite and not negative",
                             field="payload_kg", value=payload_kg, limit=0.0)
    scale = np.broadcast_to(np.asarray(mass_scale, dtype=float), (3,))
    if not np.all(np.isfinite(scale)) or np.any(scale <= 0):
        raise InvalidProblem(f"mass scale factors {scale.tolist()} must be positive",
                             field="model_error", value=scale.tolist(), limit=0.0)
    pins = machine.pins
    boom_cyl, stick_cyl, bucket_cyl = (c.mass for c in machine.cylinders)
    linkage_share = 0.5 * (machine.extras.get("rocker_and_link_mass_kg", 0.0) + 0.5 * bucket_cyl)
    parts = {
        "boom": (PointMass("boom cylinder rod-end half at A2", 0.5 * boom_cyl, pins["boom"]["A2"]),
                 PointMass("stick cylinder base half at B1", 0.5 * stick_cyl, pins["boom"]["B1"])),
        "stick": (PointMass("stick cylinder rod-end half at B2", 0.5 * stick_cyl,
                            pins["stick"]["B2"]),
                  PointMass("bucket cylinder base half at C1", 0.5 * bucket_cyl,
                            pins["stick"]["C1"]),
                  PointMass("half of rocker, link and bucket-cylinder rod end at C3",
                            linkage_share, pins["stick"]["C3"])),
        "bucket": (PointMass("half of rocker, link and bucket-cylinder rod end at C4",
                             linkage_share, pins["bucket"]["C4"]),),
    }
    out = []
    for j, body in enumerate(machine.bodies):
        lumped = combine(body.name, body.mass, body.com, lamina_inertia(body.inertia),
                         parts[JOINTS[j]])
        s = float(scale[j])
        inertia = np.asarray(lumped.inertia) * s
        lumped = LumpedBody(lumped.name, lumped.mass * s, lumped.com,
                            tuple(tuple(float(v) for v in row) for row in inertia), lumped.parts)
        if j == 2 and payload_kg > 0:
            point = payload_point if payload_point is not None else body.com
            payload = PointMass("payload", float(payload_kg), (float(point[0]), float(point[1])))
            lumped = replace(combine(lumped.name, lumped.mass, lumped.com,
                                     np.asarray(lumped.inertia), (payload,)),
                             parts=lumped.parts + (payload,))
        out.append(lumped)
    return tuple(out)
