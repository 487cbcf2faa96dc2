"""Rod acceleration: ``|c2 x + c1 u| <= max_acceleration`` (m/s^2), two rows per cylinder."""

from __future__ import annotations

import numpy as np

from planning.constraints.base import PathPoints, RodMotion, Rows
from planning.machine.model import JOINTS


class RodAcceleration:
    name = "rod acceleration"
    order = 2
    """Its peak scales as 1 / T^2 when a plan is stretched to last T."""

    def __init__(self, limits) -> None:
        self.limit = limits.max_acceleration

    def rows(self, points: PathPoints) -> Rows:
        bound = self.limit + 0.0 * points.c1
        return Rows(np.concatenate([points.c1, -points.c1], axis=1),
                    np.concatenate([points.c2, -points.c2], axis=1),
                    np.concatenate([bound, bound], axis=1),
                    tuple(f"{name} rod acceleration {side}" for side in ("up", "down")
                          for name in JOINTS))

    def ratios(self, motion: RodMotion) -> np.ndarray:
        return np.abs(motion.acceleration) / self.limit

    def peak_ratios(self, peaks) -> np.ndarray:
        """(3,) a plan's peak |rod acceleration| over its limit (``CylinderPeaks``)."""
        return peaks.acceleration / self.limit

    def describe_peak(self, peaks, index: int) -> str:
        return (f"{JOINTS[index]} rod acceleration {peaks.acceleration[index]:.4f} m/s^2 "
                f"against {self.limit[index]} m/s^2")

    def describe(self, motion: RodMotion, sample: int, column: int) -> str:
        return (f"{JOINTS[column]} rod acceleration {abs(motion.acceleration[sample, column]):.4f}"
                f" m/s^2 against {self.limit[column]} m/s^2")
