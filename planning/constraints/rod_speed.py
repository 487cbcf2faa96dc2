"""Rod speed by direction: ``v <= max_extend_speed`` extending, ``-v <= max_retract_speed``
retracting (m/s). Along a path s' >= 0, so the direction is the sign of c1: ``c1^2 x <=
v_max(direction)^2``, a bound on x alone."""

from __future__ import annotations

import numpy as np

from planning.constraints.base import PathPoints, RodMotion, Rows
from planning.machine.model import JOINTS


class RodSpeed:
    name = "rod speed"
    order = 1
    """Its peak scales as 1 / T when a plan is stretched to last T (``planners.sampling``)."""

    def __init__(self, limits) -> None:
        self.extend, self.retract = limits.max_extend_speed, limits.max_retract_speed

    def rows(self, points: PathPoints) -> Rows:
        speed = np.where(points.c1 >= 0, self.extend, self.retract)
        return Rows(np.zeros_like(points.c1), points.c1**2, speed**2 + 0.0 * points.c1,
                    tuple(f"{name} rod speed" for name in JOINTS))

    def ratios(self, motion: RodMotion) -> np.ndarray:
        v = motion.velocity
        return np.where(v >= 0, v / self.extend, -v / self.retract)

    def peak_ratios(self, peaks) -> np.ndarray:
        """(6,) a plan's peak extend and retract speed over their limits (``CylinderPeaks``),
        boom extend, boom retract, stick extend, ..."""
        return np.column_stack([peaks.extend_speed / self.extend,
                                peaks.retract_speed / self.retract]).ravel()

    def describe_peak(self, peaks, index: int) -> str:
        j, retracting = divmod(index, 2)
        way, peak, limit = (("retract", peaks.retract_speed, self.retract) if retracting
                            else ("extend", peaks.extend_speed, self.extend))
        return f"{JOINTS[j]} rod {way} speed {peak[j]:.4f} m/s against {limit[j]} m/s"

    def describe(self, motion: RodMotion, sample: int, column: int) -> str:
        v = motion.velocity[sample, column]
        way, limit = ("extend", self.extend) if v >= 0 else ("retract", self.retract)
        return (f"{JOINTS[column]} rod {way} speed {abs(v):.4f} m/s against "
                f"{limit[column]} m/s")
