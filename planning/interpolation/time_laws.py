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
    cruise, constant deceleration for ``brake`` (the same as ``blend`` when None: the paper's
    symmetric trapezoid). 0 < blend, brake and blend + brake <= 1 (= 1: a triangle).

    The cruise rate is 1 / (1 - (blend + brake) / 2) per unit time, reached at accelerations
    rate / blend and rate / brake. Jerk is zero between the switches and impulsive at them.
    """

    blend: float
    brake: float | None = None

    @classmethod
    def from_rates(cls, cruise: float, acceleration: float) -> tuple["TrapezoidLaw", float]:
        """The symmetric law and its duration (s) for a cruise rate (1/s) and blend acceleration
        (1/s^2) on s in [0, 1]; a triangle when the cruise rate cannot be reached."""
        if cruise * cruise >= acceleration:
            return cls(0.5), 2.0 / math.sqrt(acceleration)
        duration = 1.0 / cruise + cruise / acceleration
        return cls((cruise / acceleration) / duration), duration

    @property
    def fall(self) -> float:
        """The braking phase's fraction of the duration."""
        return self.blend if self.brake is None else self.brake

    @property
    def rate(self) -> float:
        """The cruise rate per unit normalised time."""
        return 1.0 / (1.0 - 0.5 * (self.blend + self.fall))

    @property
    def switch_times(self) -> tuple[float, float]:
        """Normalised times where the acceleration jumps."""
        return (self.blend, 1.0 - self.fall)

    def unit(self, tau):
        tau = np.asarray(tau, dtype=float)
        b, f, rate = self.blend, self.fall, self.rate
        rise, brake = rate / b, rate / f
        rising, falling = tau < b, tau > 1.0 - f
        late = 1.0 - tau
        s = np.where(rising, 0.5 * rise * tau**2,
                     np.where(falling, 1.0 - 0.5 * brake * late**2,
                              0.5 * rate * b + rate * (tau - b)))
        ds = np.where(rising, rise * tau, np.where(falling, brake * late, rate))
        dds = np.where(rising, rise, np.where(falling, -brake, 0.0))
        return s, ds, dds, np.zeros_like(tau)


class MovingQuinticLaw:
    """The quintic (21) from s = 0 to 1 over ``duration`` (s) with path rates (s', s'') at its
    ends (a plan that starts or ends moving), stated for 1 s like the others: in normalised time
    the end rates are s' duration and s'' duration^2. Its shape changes with the duration: no
    scaling law, and the shortest duration comes from a search."""

    switch_times = ()

    def __init__(self, duration: float, start: tuple[float, float] = (0.0, 0.0),
                 end: tuple[float, float] = (0.0, 0.0)) -> None:
        self.duration = float(duration)
        v0, a0 = start[0] * duration, start[1] * duration**2
        v1, a1 = end[0] * duration, end[1] * duration**2
        # (21) on [0, 1] from (0, v0, a0) to (1, v1, a1), highest power first (np.polyval).
        c = np.array([6.0 - 3.0 * (v0 + v1) - 0.5 * (a0 - a1),
                      -15.0 + 8.0 * v0 + 7.0 * v1 + 1.5 * a0 - a1,
                      10.0 - 6.0 * v0 - 4.0 * v1 - 1.5 * a0 + 0.5 * a1,
                      0.5 * a0, v0, 0.0])
        self._polynomials = [c] + [np.polyder(c, k) for k in (1, 2, 3)]

    def unit(self, tau, order: int = 3) -> tuple[np.ndarray, ...]:
        """(s, ds/dtau, d2s/dtau2, d3s/dtau3) at normalised times tau in [0, 1] (up to the
        derivative of ``order``)."""
        tau = np.asarray(tau, dtype=float)
        return tuple(np.polyval(c, tau) for c in self._polynomials[:order + 1])

    def passing(self, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(tau, ds/dtau, d2s/dtau2) where a law that moves forwards (ds/dtau >= 0) passes the
        positions ``s`` (M,) in [0, 1]: tau by ``PASSING_STEPS`` Newton steps on s(tau) - s
        from the linear interpolation of ``PASSING_POINTS`` evenly spaced times, kept within
        the interval of them that holds it (near machine precision where ds/dtau is not ~0;
        where it is, the rates there are ~0 too)."""
        s = np.asarray(s, dtype=float)
        position, rate, curvature = self._polynomials[:3]
        grid = np.linspace(0.0, 1.0, PASSING_POINTS)
        along = np.polyval(position, grid)
        k = np.clip(np.searchsorted(along, s, side="right") - 1, 0, grid.size - 2)
        low, high = grid[k], grid[k + 1]
        tau = np.clip(np.interp(s, along, grid), low, high)
        for _ in range(PASSING_STEPS):
            slope = np.polyval(rate, tau)
            with np.errstate(divide="ignore", invalid="ignore"):
                step = (np.polyval(position, tau) - s) / slope
            tau = np.clip(np.where(slope > 0, tau - step, tau), low, high)
        return tau, np.polyval(rate, tau), np.polyval(curvature, tau)


PASSING_POINTS = 1001
"""Times at which ``MovingQuinticLaw.passing`` interpolates a law's positions."""
PASSING_STEPS = 2
"""Newton steps of ``MovingQuinticLaw.passing`` from its interpolation (off by about 1e-7 of
tau between times 1e-3 apart; two quadratic steps leave round-off where ds/dtau is of order 1)."""
