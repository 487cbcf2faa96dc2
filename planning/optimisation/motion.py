"""Joint motion of an optimised plan, evaluated exactly at any time (numpy only).

Two kinds, one interface (``duration``, ``knots``, ``sample(t)``):

- ``JointMotion``: the joint angles themselves are a ``PiecewiseQuartic`` (joint-space minimum
  jerk: constant snap, continuous jerk) or a ``PiecewiseCubic``.
- ``PathMotion``: a geometric path q(s) followed with a time law s(t) that is a ``PiecewiseCubic``
  (path minimum jerk); joint derivatives follow by the chain rule.

Arrays are time-major, columns boom, stick, bucket: rad, rad/s, rad/s^2, rad/s^3.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from planning.optimisation.timelaw import PiecewiseCubic, PiecewiseQuartic
from planning.trajectory import JointStates


PathDerivatives = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]
"""s (M,) -> (q, dq/ds, d2q/ds2, d3q/ds3), each (M, 3)."""


@dataclass(frozen=True)
class JointMotion:
    """Joint angles as exact piecewise polynomials between knots (constant snap: quartics)."""

    joints: PiecewiseQuartic | PiecewiseCubic

    @property
    def duration(self) -> float:
        """s."""
        return self.joints.duration

    @property
    def knots(self) -> np.ndarray:
        """(N+1,) s: where the jerk may jump."""
        return self.joints.knots

    def sample(self, t) -> JointStates:
        """Joint motion at times ``t`` (M,) s (clipped to [0, duration])."""
        return JointStates(*self.joints.evaluate(t))

    def stretched(self, factor: float) -> JointMotion:
        """The same joint path, ``factor`` times slower."""
        return JointMotion(self.joints.stretched(factor))


@dataclass(frozen=True)
class PathMotion:
    """q(s(t)): a path ``derivatives`` of s in [0, 1] and a piecewise-cubic time law ``time_law``.

    By the chain rule, q' = q_s s', q'' = q_ss s'^2 + q_s s'', and
    q''' = q_sss s'^3 + 3 q_ss s' s'' + q_s s'''. Exact for the piecewise-cubic s(t).
    """

    time_law: PiecewiseCubic | PiecewiseQuartic   # D = 1: s (1), s' (1/s), s'' (1/s^2), ...
    derivatives: PathDerivatives

    @property
    def duration(self) -> float:
        """s."""
        return self.time_law.duration

    @property
    def knots(self) -> np.ndarray:
        """(N+1,) s: where the time law's jerk may jump."""
        return self.time_law.knots

    def sample(self, t) -> JointStates:
        """Joint motion at times ``t`` (M,) s (clipped to [0, duration])."""
        s, sd, sdd, sddd = (column[:, :1] for column in self.time_law.evaluate(t))
        q, q_s, q_ss, q_sss = self.derivatives(s[:, 0])
        return JointStates(q, q_s * sd, q_ss * sd**2 + q_s * sdd,
                            q_sss * sd**3 + 3.0 * q_ss * sd * sdd + q_s * sddd)

    def stretched(self, factor: float) -> PathMotion:
        """The same path, ``factor`` times slower."""
        return PathMotion(self.time_law.stretched(factor), self.derivatives)
