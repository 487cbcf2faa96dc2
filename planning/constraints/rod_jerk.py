"""Rod jerk: ``|L'''| <= max_jerk`` (m/s^3), bounded by the jerk-limited method only. Its NLP
holds it as bounds on the rod's third derivative along the path
(``optimisation/jerk_limited.py``); here is the check of a plan's peaks against it."""

from __future__ import annotations

import numpy as np

from planning.machine.model import JOINTS


class RodJerk:
    name = "rod jerk"
    order = 3
    """Its peak scales as 1 / T^3 when a plan is stretched to last T."""

    def __init__(self, limits) -> None:
        self.limit = limits.max_jerk

    def peak_ratios(self, peaks) -> np.ndarray:
        """(3,) a plan's peak |rod jerk| over its limit (``CylinderPeaks.jerk``)."""
        return peaks.jerk / self.limit

    def describe_peak(self, peaks, index: int) -> str:
        return (f"{JOINTS[index]} rod jerk {peaks.jerk[index]:.4f} m/s^3 against "
                f"{self.limit[index]} m/s^3")
