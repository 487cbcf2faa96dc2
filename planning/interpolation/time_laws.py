"""Time laws s(t) on a path parameter s in [0, 1], rest to rest.

Each law is stated for a duration of 1 s (``unit``): stretched to duration T, s(t) = s1(t / T),
so ds/dt scales by 1/T, d2s/dt2 by 1/T^2 and d3s/dt3 by 1/T^3. That is what makes the shortest
duration under rod speed and acceleration limits exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planning.interpolation.quintic import QuinticSpline


@dataclass(frozen=True)
class QuinticLaw:
    """The paper's quintic (21) from s = 0 to 1 in 1 s, at rest at both ends."""

    def unit(self, tau) -> tuple[np.ndarray, ...]:
        """(s, s', s'', s''') at normalised times tau in [0, 1]."""
        spline = _UNIT_QUINTIC
        tau = np.asarray(tau, dtype=float)
        return tuple(spline(tau, order)[:, 0] for order in range(4))

    switch_times = ()


_UNIT_QUINTIC = QuinticSpline([0.0, 1.0], [[0.0], [1.0]], 0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class TrapezoidLaw:
    """LSPB from s = 0 to 1 in 1 s: constant acceleration for ``blend`` (fraction of the duration),
    cruise, constant deceleration for ``blend``. 0 < blend <= 1/2 (1/2 is a triangle).

    The cruise rate is 1 / (1 - blend) and the blend acceleration 1 / (blend (1 - blend)), per
    unit time. Jerk is zero between the switches and impulsive at them.
    """

    blend: float

    @classmethod
    def from_rates(cls, cruise: float, acceleration: float) -> tuple["TrapezoidLaw", float]:
        """The law and its duration (s) for a cruise rate (1/s) and blend acceleration (1/s^2)
        on s in [0, 1]; a triangle when the cruise rate cannot be reached."""
        if cruise * cruise >= acceleration:
            return cls(0.5), 2.0 / math.sqrt(acceleration)
        duration = 1.0 / cruise + cruise / acceleration
        return cls((cruise / acceleration) / duration), duration

    @property
    def switch_times(self) -> tuple[float, float]:
        """Normalised times where the acceleration jumps."""
        return (self.blend, 1.0 - self.blend)

    def unit(self, tau):
        tau = np.asarray(tau, dtype=float)
        b = self.blend
        rate = 1.0 / (1.0 - b)
        acceleration = rate / b
        rising, falling = tau < b, tau > 1.0 - b
        late = 1.0 - tau
        s = np.where(rising, 0.5 * acceleration * tau**2,
                     np.where(falling, 1.0 - 0.5 * acceleration * late**2,
                              0.5 * acceleration * b**2 + rate * (tau - b)))
        ds = np.where(rising, acceleration * tau, np.where(falling, acceleration * late, rate))
        dds = np.where(rising, acceleration, np.where(falling, -acceleration, 0.0))
        return s, ds, dds, np.zeros_like(tau)
