"""The machine model: one frozen description of a backhoe, loaded once from ``planning/models/``.

Pins are 2-D points (m) in the frame of the body that carries them; see ``planning/models/*.toml`` for the
frame conventions. Joint quantities are ordered boom, stick, bucket everywhere (``JOINTS``).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

import numpy as np

from planning.kinematics.linkage import LinkageConstants

JOINTS: tuple[str, str, str] = ("boom", "stick", "bucket")
"""Joint and cylinder names, in the order of every (..., 3) array."""

Point = tuple[float, float]


@dataclass(frozen=True)
class Cylinder:
    """A double-acting hydraulic cylinder, lengths pin to pin (m)."""

    name: str
    min_length: float          # m, fully retracted
    max_length: float          # m, fully extended
    bore: float                # m, piston diameter
    rod: float                 # m, rod diameter
    max_speed: float           # m/s, rod speed limit
    max_acceleration: float    # m/s^2, rod acceleration limit
    mass: float                # kg
    max_jerk: float = float("inf")   # m/s^3, rod jerk limit (the jerk_limited method's)

    @property
    def stroke(self) -> float:
        """Usable stroke (m)."""
        return self.max_length - self.min_length

    @property
    def piston_area(self) -> float:
        """Piston-side area (m^2)."""
        return np.pi * self.bore**2 / 4

    @property
    def annulus_area(self) -> float:
        """Rod-side (annulus) area (m^2)."""
        return np.pi * (self.bore**2 - self.rod**2) / 4


@dataclass(frozen=True)
class Body:
    """A rigid link: mass (kg), centre of mass in its own frame (m), inertia about it (kg m^2)."""

    name: str
    mass: float
    com: Point
    inertia: float


@dataclass(frozen=True, eq=False)
class Machine:
    """A backhoe model. Immutable; compared and hashed by identity (one instance per data file)."""

    id: str
    name: str
    estimated: bool
    pins: Mapping[str, Mapping[str, Point]]   # body -> pin -> (x, y), m, body frame
    rocker: float                             # m, |C3 C2|
    link: float                               # m, |C2 C4|
    assembly_sign: int                        # +1: C2 left of ray C3->C4
    cylinders: tuple[Cylinder, Cylinder, Cylinder]
    bodies: tuple[Body, Body, Body]
    nominal_joint_ranges: np.ndarray          # (3, 2) rad, as the data file rounds them
    joint_limits: np.ndarray                  # (3, 2) rad, where the cylinders reach their ends
    o1_height: float                          # m, boom foot pin above ground
    linkage_constants: LinkageConstants
    extras: Mapping[str, float]               # further SI scalars of the data file (masses, pressures)
    reference_pose: Mapping[str, object]

    @property
    def segment_lengths(self) -> tuple[float, float, float]:
        """|O1 O2|, |O2 O3|, |O3 tip| (m): the planar 3R chain of the tooth tip."""
        return (float(np.hypot(*self.pins["boom"]["O2"])),
                float(np.hypot(*self.pins["stick"]["O3"])),
                float(np.hypot(*self.pins["bucket"]["tip"])))

    @property
    def min_lengths(self) -> np.ndarray:
        """(3,) fully retracted cylinder lengths (m)."""
        return np.array([c.min_length for c in self.cylinders])

    @property
    def max_lengths(self) -> np.ndarray:
        """(3,) fully extended cylinder lengths (m)."""
        return np.array([c.max_length for c in self.cylinders])

    @property
    def max_speeds(self) -> np.ndarray:
        """(3,) rod speed limits (m/s)."""
        return np.array([c.max_speed for c in self.cylinders])

    @property
    def max_accelerations(self) -> np.ndarray:
        """(3,) rod acceleration limits (m/s^2)."""
        return np.array([c.max_acceleration for c in self.cylinders])

    @property
    def max_jerks(self) -> np.ndarray:
        """(3,) rod jerk limits (m/s^3)."""
        return np.array([c.max_jerk for c in self.cylinders])


def frozen_pins(pins: Mapping[str, Mapping[str, Point]]) -> Mapping[str, Mapping[str, Point]]:
    """Read-only copy of a body -> pin -> point table."""
    return MappingProxyType({body: MappingProxyType(dict(table)) for body, table in pins.items()})
