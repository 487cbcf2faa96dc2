"""Quintic polynomials, equations (18)-(21) of the paper, and C4 chains of them through waypoints.

Shapes: times are scalars or (N,); positions, velocities and accelerations are (..., D) arrays for
D joints (any unit u: u, u/s, u/s^2).
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import PPoly, make_interp_spline

from planning.trajectory import JointStates


def quintic_coefficients(t0: float, tf: float, start, end) -> np.ndarray:
    """Coefficients a0..a5 of (18) meeting position, velocity, acceleration at t0 and tf.

    ``start`` and ``end`` are (position, velocity, acceleration) triples of (D,) arrays (or
    scalars). Solves the 6x6 system (21) as printed; returns a (6, D) array, ascending powers of
    absolute time t. For long horizons pass t0 = 0 and a local time, as ``QuinticSpline`` does:
    (21) in absolute time is badly conditioned once t^5 is large.
    """
    def rows(t):
        return [[1, t, t**2, t**3, t**4, t**5],
                [0, 1, 2 * t, 3 * t**2, 4 * t**3, 5 * t**4],
                [0, 0, 2, 6 * t, 12 * t**2, 20 * t**3]]

    matrix = np.array(rows(float(t0)) + rows(float(tf)))
    rhs = np.array([np.broadcast_to(np.asarray(v, dtype=float), np.shape(start[0]) or ())
                    for v in (*start, *end)], dtype=float)
    return np.linalg.solve(matrix, rhs.reshape(6, -1)).reshape((6,) + np.shape(rhs)[1:])


class QuinticSpline:
    """Joint motion through waypoints: one quintic (21) per segment, continuous to the 4th derivative.

    ``knots`` (M,) strictly increasing times (s), ``waypoints`` (M, D). Velocity and acceleration are
    given at both ends; at interior waypoints they are chosen so that jerk and snap are continuous
    too (the interpolating quintic spline, from scipy), then each segment is solved by (21). With two
    waypoints this is exactly the paper's single quintic.
    """

    def __init__(self, knots, waypoints, start_velocity, start_acceleration,
                 end_velocity, end_acceleration) -> None:
        knots = np.asarray(knots, dtype=float)
        waypoints = np.asarray(waypoints, dtype=float)
        start_velocity, start_acceleration, end_velocity, end_acceleration = (
            np.broadcast_to(np.asarray(v, dtype=float), waypoints.shape[1:])
            for v in (start_velocity, start_acceleration, end_velocity, end_acceleration))
        if knots.size > 2:
            spline = make_interp_spline(
                knots, waypoints, k=5,
                bc_type=([(1, start_velocity), (2, start_acceleration)],
                         [(1, end_velocity), (2, end_acceleration)]))
            velocity, acceleration = spline(knots, 1), spline(knots, 2)
            velocity[[0, -1]] = start_velocity, end_velocity
            acceleration[[0, -1]] = start_acceleration, end_acceleration
        else:
            velocity = np.stack([start_velocity, end_velocity])
            acceleration = np.stack([start_acceleration, end_acceleration])
        segments = [
            quintic_coefficients(0.0, knots[i + 1] - knots[i],
                                 (waypoints[i], velocity[i], acceleration[i]),
                                 (waypoints[i + 1], velocity[i + 1], acceleration[i + 1]))
            for i in range(knots.size - 1)]
        # PPoly wants descending powers of local time, shape (6, segments, D).
        coefficients = np.stack(segments, axis=1)[::-1]
        self.knots = knots
        self._derivatives = [PPoly(coefficients, knots, extrapolate=False)]
        for _ in range(3):
            self._derivatives.append(self._derivatives[-1].derivative())

    @property
    def duration(self) -> float:
        """Total time span (s)."""
        return float(self.knots[-1] - self.knots[0])

    def __call__(self, t, order: int = 0) -> np.ndarray:
        """Position (order 0) or its 1st-3rd time derivative at times ``t``: shape (N, D)."""
        t = np.clip(np.asarray(t, dtype=float), self.knots[0], self.knots[-1])
        return self._derivatives[order](t)

    def states(self, t) -> JointStates:
        """Position and its first three derivatives at times ``t`` (joint splines: D = 3)."""
        return JointStates(*(self(t, order) for order in range(4)))
