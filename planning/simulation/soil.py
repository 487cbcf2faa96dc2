"""Digging resistance at the bucket teeth: a soil and the force it puts on the tooth tip.

The classic empirical law of Russian excavator theory (N. G. Dombrovsky; Yu. A. Vetrov) takes the
tangential digging resistance proportional to the chip cross-section:

    F_t = k * b * h

with ``k`` the specific cutting resistance of the soil (Pa), ``b`` the bucket's cutting width (m)
and ``h`` the chip thickness (m), here the tooth's depth below the ground surface (ground at
``y = -o1_height`` in the world frame). ``F_t`` opposes the tooth velocity; a normal component
``F_n = psi F_t`` acts perpendicular to it, here on the side that pushes the tooth up towards the
surface (out of the cut). Both fade smoothly to zero when the tooth stops (``SMOOTHING_SPEED``): a
still tooth is not pushed.

Default soils, by the four digging categories of that literature (I light, II medium, III
heavy, IV very heavy soils). The ``k`` values are mid-range figures of the ranges commonly
reproduced from N. G. Dombrovsky, "Single-bucket excavators" (Odnokovshovye ekskavatory, 1969)
and Yu. A. Vetrov, "Soil cutting by earth-moving machines" (Rezanie gruntov zemleroinymi
mashinami, Mashinostroenie, 1971) for toothed buckets of this size class: I 20-60 kPa,
II 60-130 kPa, III 120-200 kPa, IV 180-300 kPa. They were taken from secondary sources and not
checked against the primary tables here: treat them as orders of magnitude and replace them with
measured values where known. ``psi = 0.1 ... 0.45`` in the same literature; 0.2 here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType

from planning.errors import InvalidProblem

SMOOTHING_SPEED = 0.05
"""m/s: the resistance's direction is ``v / sqrt(|v|^2 + SMOOTHING_SPEED^2)``, so it fades to zero
below this tooth speed (keeps the contact from acting like a stiff damper on a 1 ms step)."""


@dataclass(frozen=True)
class Soil:
    """A soil: specific cutting resistance (Pa) and normal-to-tangential ratio psi."""

    name: str
    specific_cutting_resistance_pa: float
    normal_ratio: float = 0.2
    description: str = ""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.specific_cutting_resistance_pa)
                and self.specific_cutting_resistance_pa >= 0):
            raise InvalidProblem(f"soil '{self.name}': specific cutting resistance "
                                 f"{self.specific_cutting_resistance_pa} Pa must be >= 0",
                                 field="soil.specific_cutting_resistance_pa",
                                 value=self.specific_cutting_resistance_pa, limit=0.0)
        if not (math.isfinite(self.normal_ratio) and 0 <= self.normal_ratio <= 1):
            raise InvalidProblem(f"soil '{self.name}': normal ratio {self.normal_ratio} must be "
                                 "in [0, 1]", field="soil.normal_ratio",
                                 value=self.normal_ratio, limit=[0.0, 1.0])


SOILS = MappingProxyType({
    "I": Soil("I", 40e3, 0.2, "category I: sand, sandy loam, loose soil, peat"),
    "II": Soil("II", 95e3, 0.2, "category II: loam, fine gravel, light clay"),
    "III": Soil("III", 160e3, 0.2, "category III: dense loam, medium clay, loose gravel"),
    "IV": Soil("IV", 240e3, 0.2, "category IV: heavy clay, dense gravelly soil"),
})
"""The default soils by digging category (read-only)."""


def resolve_soil(soil) -> Soil | None:
    """``None``, a ``Soil``, or the name of a default soil (``"I"`` ... ``"IV"``)."""
    if soil is None or isinstance(soil, Soil):
        return soil
    if isinstance(soil, str) and soil in SOILS:
        return SOILS[soil]
    raise InvalidProblem(f"unknown soil {soil!r}; known: {sorted(SOILS)} or a Soil",
                         field="soil", value=str(soil), limit=sorted(SOILS))


def tooth_force(resistance_per_depth: float, normal_ratio: float, ground_y: float,
                tip_y: float, vx: float, vy: float) -> tuple[float, float]:
    """Digging force on the tooth (N, world x and y) for a tooth at height ``tip_y`` (m) moving at
    (``vx``, ``vy``) (m/s). ``resistance_per_depth = k b`` (N/m); zero above ``ground_y``."""
    depth = ground_y - tip_y
    if depth <= 0.0:
        return 0.0, 0.0
    scale = resistance_per_depth * depth / math.sqrt(vx * vx + vy * vy
                                                     + SMOOTHING_SPEED * SMOOTHING_SPEED)
    # tangential -t * v_hat; the normal is v_hat turned by 90 degrees, on the side with n_y >= 0
    nx, ny = -vy, vx
    if ny < 0.0:
        nx, ny = -nx, -ny
    return (scale * (-vx + normal_ratio * nx), scale * (-vy + normal_ratio * ny))


def tooth_forces(resistance_per_depth: float, normal_ratio: float, ground_y: float, tip_y,
                 velocity, smoothing_speed: float = SMOOTHING_SPEED):
    """``tooth_force`` for arrays: tips at heights ``tip_y`` (N,) (m) moving at ``velocity``
    (N, 2) (m/s); (N, 2) forces (N). ``smoothing_speed`` 0 gives the full resistance at any
    tooth speed (the bound a planner plans for), its direction that of ``velocity``."""
    import numpy as np

    velocity = np.asarray(velocity, dtype=float)
    depth = np.maximum(ground_y - np.asarray(tip_y, dtype=float), 0.0)
    norm = np.sqrt(np.sum(velocity**2, axis=-1) + smoothing_speed**2)
    scale = np.divide(resistance_per_depth * depth, norm, out=np.zeros_like(depth),
                      where=norm > 0)
    normal = np.stack([-velocity[..., 1], velocity[..., 0]], axis=-1)
    normal *= np.where(normal[..., 1:] < 0.0, -1.0, 1.0)
    return scale[..., None] * (-velocity + normal_ratio * normal)
