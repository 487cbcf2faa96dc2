"""What a minimum-jerk solve returns: the exact motion, its costs, its dense rod peaks and what the
solver did (numpy only)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.optimisation.motion import JointMotion, JointStates, PathMotion
from planning.planners.problem import CylinderPeaks, RodLimits


@dataclass(frozen=True)
class MinJerkResult:
    """A minimum-jerk plan.

    ``motion`` is exact at any time (piecewise polynomial, or a path through a piecewise-polynomial
    time law); ``sample(t)`` evaluates it. Costs: ``jerk_cost`` is the integral over [0, T] of the
    squared joint jerk summed over the three joints (rad^2/s^5); ``time_cost`` is
    ``time_weight * duration`` (same unit) when the duration was free, 0 when it was given.
    ``peaks`` are the rod speed and acceleration peaks found on a dense grid (16 points per
    optimiser interval, every knot included) and ``peak_ratio`` the largest peak / limit there
    (<= 1 - 1e-5 on every returned plan). ``status`` is Ipopt's return status of the solve that
    produced the plan; ``iterations`` and ``solve_time`` (s, wall) add up every Ipopt run of the
    call (a retry, a shortest-duration search); ``build_time`` (s) is the one-time solver build
    paid by this call (0 when a built solver was reused). ``time_stretch`` >= 1 is a uniform
    slow-down applied after the solve (free-time, rest-to-rest only) when the dense re-check found a
    limit crossed between knots; ``margin`` is the relative margin the rod rows held at the knots.
    ``shortest_duration`` (s) is set when the call had to compute it.
    """

    motion: JointMotion | PathMotion
    jerk_cost: float                    # rad^2/s^5
    time_cost: float                    # rad^2/s^5
    time_weight: float                  # rad^2/s^6, 0 for a given duration
    peaks: CylinderPeaks                # m/s, m/s^2, (3,) each
    peak_ratio: float
    limits: RodLimits
    status: str
    iterations: int
    solve_time: float                   # s
    build_time: float                   # s
    intervals: int
    waypoint_times: np.ndarray          # (M,) s; [0, T] for a path
    waypoint_error: float               # largest miss of a waypoint or end state (rad, rad/s...)
    time_stretch: float = 1.0
    margin: float = 0.0
    shortest_duration: float | None = None

    @property
    def duration(self) -> float:
        """T (s)."""
        return self.motion.duration

    @property
    def knots(self) -> np.ndarray:
        """(N+1,) s: the optimiser's interval boundaries, where the jerk may jump."""
        return self.motion.knots

    @property
    def cost(self) -> float:
        """``jerk_cost + time_cost`` (rad^2/s^5)."""
        return self.jerk_cost + self.time_cost

    def sample(self, t) -> JointStates:
        """Joint angle, velocity, acceleration and jerk at times ``t`` (M,) s: four (M, 3) arrays,
        columns boom, stick, bucket; times outside [0, T] are clipped to it."""
        return self.motion.sample(t)
