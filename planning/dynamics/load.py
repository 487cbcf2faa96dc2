"""The load a plan is made for: soil in the bucket and the soil the teeth cut."""

from __future__ import annotations

import math
from dataclasses import dataclass

from planning.errors import InvalidProblem
from planning.machine.model import Machine
from planning.simulation.soil import Soil, resolve_soil

PAYLOAD_CEILING = 2.0
"""The heaviest payload planned for, as a multiple of the bucket's rated soil mass
(``full_bucket_soil_kg`` of the machine file): beyond it the request is refused."""


@dataclass(frozen=True)
class Load:
    """``payload_kg`` (kg, a point mass at the bucket's centre of mass) and ``soil`` (the digging
    resistance at the teeth below the ground, ``planning.simulation.soil``; None: no soil)."""

    payload_kg: float = 0.0
    soil: Soil | None = None

    @classmethod
    def of(cls, machine: Machine, payload_kg: float = 0.0, soil=None,
           field: str = "load.") -> "Load":
        """A validated load: payload finite, not negative and at most ``PAYLOAD_CEILING`` times
        the bucket's rated soil mass; soil a ``Soil``, a category ``"I"``..``"IV"`` or None.
        ``field``: the prefix of the fields named in errors (``"load."``; ``""`` at the top)."""
        rated = float(machine.extras.get("full_bucket_soil_kg", math.inf))
        ceiling = PAYLOAD_CEILING * rated
        if not (isinstance(payload_kg, (int, float)) and math.isfinite(payload_kg)
                and 0.0 <= payload_kg <= ceiling):
            raise InvalidProblem(
                f"{field}payload = {payload_kg} kg must be between 0 and {ceiling:g} kg "
                f"({PAYLOAD_CEILING:g} x the bucket's rated {rated:g} kg of soil)",
                field=f"{field}payload", value=payload_kg, limit=ceiling)
        try:
            soil = resolve_soil(soil)
        except InvalidProblem as error:
            raise InvalidProblem(error.message.replace("unknown soil", f"unknown {field}soil"),
                                 field=f"{field}soil", value=error.value,
                                 limit=error.limit) from None
        if soil is not None and not machine.extras.get("bucket_width_m", 0.0) > 0:
            raise InvalidProblem(f"machine '{machine.id}' states no bucket_width_m for the "
                                 "digging resistance", field=f"{field}soil")
        return cls(float(payload_kg), soil)
