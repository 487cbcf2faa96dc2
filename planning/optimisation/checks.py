"""After-the-solve checks of an optimised motion: its rod peaks and joint-range extrema, found
exactly, and the integrated squared jerk (numpy only).

The optimiser enforces the rod limits at its knots only; these checks look between them, on the
exact piecewise-polynomial motion, and find its peaks exactly (``planning.planners.peaks``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planning.kinematics.cylinders import cylinder_motion
from planning.machine.model import JOINTS, Machine
from planning.optimisation.motion import JointMotion, PathMotion
from planning.optimisation.rod_rows import flow_coefficients
from planning.planners.problem import CylinderPeaks, RodLimits
from planning.planners.peaks import motion_peaks
from planning.planners.sampling import rate_ratios
from planning.trajectory import PlanMotion

DENSE_POINTS_PER_INTERVAL = 16
"""Grid points per optimiser interval for the dense re-check (the motion is smooth inside one)."""

GAUSS_POINTS = 6
"""Gauss-Legendre points per interval for a path motion's jerk integral (exact to degree 11)."""
GAUSS = np.polynomial.legendre.leggauss(GAUSS_POINTS)
"""Their nodes and weights on [-1, 1] (taken once: about 0.1 ms each time)."""


@dataclass(frozen=True)
class DenseCheck:
    """What the re-check finds: rod peaks, their worst ratio to the limits, joint excursion."""

    peaks: CylinderPeaks
    ratio: float                 # largest peak / limit over every limit
    reason: str                  # names the cylinder and quantity that set ``ratio``
    rate_ratio: float            # largest of the speed (by direction) and pump-flow ratios
    acceleration_ratio: float    # largest peak acceleration / limit
    range_excess: float          # rad, furthest excursion outside a joint range (0 when inside)
    range_reason: str            # names the joint, or "" when inside
    points: int

    def stretched(self, factor: float, limits: RodLimits) -> DenseCheck:
        """The check of the same motion ``factor`` times slower (``motion.stretched``): its
        peaks scaled exactly (rates / factor, accelerations / factor^2), the joint path and its
        range excursion the same: what ``dense_check`` of the stretched motion finds, to
        rounding, without evaluating it again."""
        return _check(self.peaks.scaled(factor), limits, self.range_excess, self.range_reason,
                      self.points)


def _check(peaks: CylinderPeaks, limits: RodLimits, range_excess: float, range_reason: str,
           points: int) -> DenseCheck:
    """A ``DenseCheck`` of ``peaks`` against ``limits``, with the joints' range excursion."""
    rate, acceleration, rate_reason, acceleration_reason = rate_ratios(peaks, limits)
    ratio, reason = (rate, rate_reason) if rate >= acceleration else \
        (acceleration, acceleration_reason)
    return DenseCheck(peaks, ratio, reason, rate, acceleration, range_excess, range_reason,
                      points)


def dense_check(machine: Machine, motion: JointMotion | PathMotion, limits: RodLimits,
                per_interval: int = DENSE_POINTS_PER_INTERVAL) -> DenseCheck:
    """Rod peaks and joint-range excursion of ``motion`` as a plan's motion, found exactly
    (``planning.planners.peaks.motion_peaks``): a grid of ``per_interval`` points per interval
    refined around every maximum."""
    found = motion_peaks(machine, PlanMotion.of_piece(motion.sample, motion.duration,
                                                      motion.knots), per_interval, joints=True)
    highest, lowest = found.highest, found.lowest
    low, high = machine.joint_limits[:, 0], machine.joint_limits[:, 1]
    excess = np.maximum(low - lowest, highest - high)
    j = int(np.argmax(excess))
    range_excess = max(float(excess[j]), 0.0)
    range_reason = (f"{JOINTS[j]} angle leaves [{low[j]:.6f}, {high[j]:.6f}] rad by "
                    f"{range_excess:.3g} rad") if range_excess > 0 else ""
    return _check(found.rods, limits, range_excess, range_reason,
                  per_interval * (motion.knots.size - 1))


def squared_jerk_integral(motion: JointMotion | PathMotion) -> float:
    """Integral over the motion of the summed squared joint jerk (rad^2/s^5).

    Exact for a ``JointMotion`` (constant snap per interval: the jerk is linear); Gauss-Legendre
    with ``GAUSS_POINTS`` per interval for a ``PathMotion`` (its jerk is smooth inside one)."""
    if isinstance(motion, JointMotion):
        return float(motion.joints.squared_jerk_integral().sum())
    nodes, weights = GAUSS
    knots = motion.knots
    half = np.diff(knots)[:, None] / 2
    t = (knots[:-1, None] + half * (nodes + 1)).ravel()
    jerk = motion.sample(t).qddd
    return float(np.sum((half * weights).ravel() * np.sum(jerk**2, axis=1)))


def row_ratios(machine: Machine, motion: JointMotion | PathMotion, limits: RodLimits,
               per_interval: int = DENSE_POINTS_PER_INTERVAL) -> tuple[np.ndarray, np.ndarray]:
    """(t (M,) s, ratios (M, R)): on a grid of ``per_interval`` points per interval, each rod
    row's value over its limit, in the rod rows' order at a point (``rod_rows.rod_bounds``):
    speed by direction, |acceleration|, then (with a pump-flow limit) the eight flow rows."""
    knots = motion.knots
    t = np.unique(np.concatenate([np.linspace(knots[i], knots[i + 1], per_interval + 1)
                                  for i in range(knots.size - 1)]))
    states = motion.sample(t)
    _lengths, velocity, acceleration = cylinder_motion(machine, states.q, states.qd, states.qdd)
    ratios = [np.where(velocity > 0, velocity / limits.max_extend_speed,
                       -velocity / limits.max_retract_speed),
              np.abs(acceleration) / limits.max_acceleration]
    if limits.max_pump_flow is not None:
        ratios.append(velocity @ flow_coefficients(limits.piston_area, limits.annulus_area).T
                      / limits.max_pump_flow)
    return t, np.hstack(ratios)
