"""Shared problems and the one check every optimised plan must pass, with independent references."""

from __future__ import annotations

import numpy as np

from planning.interpolation.quintic import QuinticSpline
from tests import oracles

DIG = np.radians([[0.0, -90.0, -60.0], [20.0, -60.0, -20.0]])
THREE = np.radians([[0.0, -90.0, -60.0], [20.0, -60.0, -20.0], [-10.0, -100.0, -90.0]])
RECHECK_POINTS_PER_INTERVAL = 384
"""The re-check grid: 12 times denser than the optimiser's own dense check of a joint motion (32
points per interval), and containing it."""


def length_derivatives(machine, q, step=1e-4):
    """dL/dtheta and d2L/dtheta2 (N, 3) by central differences of the circle-intersection oracle:
    independent of the linkage chain, the jets and CasADi."""
    lengths = [oracles.cylinder_lengths(machine, q + k * step * np.eye(3)[j])
               for j in range(3) for k in (-1, 0, 1)]
    first = np.stack([(lengths[3 * j + 2][:, j] - lengths[3 * j][:, j]) / (2 * step)
                      for j in range(3)], axis=1)
    second = np.stack([(lengths[3 * j + 2][:, j] - 2 * lengths[3 * j + 1][:, j]
                        + lengths[3 * j][:, j]) / step**2 for j in range(3)], axis=1)
    return first, second


def recheck_times(result, per_interval=RECHECK_POINTS_PER_INTERVAL):
    knots = result.knots
    fractions = np.arange(per_interval) / per_interval
    inner = (knots[:-1, None] + np.diff(knots)[:, None] * fractions).ravel()
    return np.concatenate([inner, knots[-1:]])


def rod_motion(machine, result, t):
    """Rod speed (m/s) and acceleration (m/s^2), (N, 3), from the oracle's length derivatives."""
    q, qd, qdd, _ = result.sample(t)
    first, second = length_derivatives(machine, q)
    return first * qd, second * qd**2 + first * qdd


def assert_within_limits(machine, result):
    """No rod limit crossed and no joint range left on a grid of 192 points per interval; the
    reported peaks are the real ones (exact: at or above the grid's, and close to them);
    the samples' derivatives are derivatives."""
    t = recheck_times(result)
    speed, acceleration = rod_motion(machine, result, t)
    limits = result.limits
    peak_speed, peak_acceleration = np.abs(speed).max(axis=0), np.abs(acceleration).max(axis=0)
    extend, retract = np.maximum(speed, 0.0), np.maximum(-speed, 0.0)
    pistons = np.array([c.piston_area for c in machine.cylinders])
    annuli = np.array([c.annulus_area for c in machine.cylinders])
    flow = float((extend @ pistons + retract @ annuli).max())
    tolerance = 1 + 1e-6
    assert np.all(peak_speed <= limits.max_speed * tolerance), peak_speed
    assert np.all(extend.max(axis=0) <= limits.max_extend_speed * tolerance)
    assert np.all(retract.max(axis=0) <= limits.max_retract_speed * tolerance)
    assert np.all(peak_acceleration <= limits.max_acceleration * tolerance), peak_acceleration
    if limits.max_pump_flow is not None:
        assert flow <= limits.max_pump_flow * tolerance, flow
    for reported, found in ((result.peaks.speed, peak_speed),
                            (result.peaks.acceleration, peak_acceleration),
                            (result.peaks.extend_speed, extend.max(axis=0)),
                            (result.peaks.retract_speed, retract.max(axis=0)),
                            (result.peaks.pump_flow, flow)):
        # reported peaks are exact, so at or above any grid's (the oracle's second differences
        # of lengths are good to about 2e-7), and above it by no more than the grid can miss
        assert np.all(found <= reported * (1 + 5e-7) + 1e-12), (reported, found)
        assert np.all(reported <= found * (1 + 1e-5) + 1e-12), (reported, found)
    q = result.sample(t).q
    assert np.all(q >= machine.joint_limits[:, 0] - 1e-12)      # rounding only
    assert np.all(q <= machine.joint_limits[:, 1] + 1e-12)
    assert_derivatives_integrate(result, t)
    return peak_speed, peak_acceleration


def assert_derivatives_integrate(result, t, relative=1e-7):
    """Each sampled derivative integrates to the change of the quantity below it between grid
    points (Simpson's rule for q and qd, midpoint rule for the jerk, whose samples at a knot are
    the next interval's). Exact for piecewise cubics; O(dt^5) or O(dt^3) for a path's motion."""
    now, middle = result.sample(t), result.sample((t[1:] + t[:-1]) / 2)
    dt = np.diff(t)[:, None]
    pairs = ((now.q, now.qd, middle.qd, True), (now.qd, now.qdd, middle.qdd, True),
             (now.qdd, None, middle.qddd, False))
    for quantity, derivative, derivative_middle, simpson in pairs:
        change = np.diff(quantity, axis=0)
        if simpson:
            integral = dt / 6 * (derivative[:-1] + 4 * derivative_middle + derivative[1:])
        else:
            integral = dt * derivative_middle
        scale = np.abs(quantity).max() + 1e-12
        assert np.abs(change - integral).max() <= relative * scale


def jerk_integral(result, points_per_interval=8):
    """Integral of the summed squared joint jerk by Gauss-Legendre on the result's own samples."""
    nodes, weights = np.polynomial.legendre.leggauss(points_per_interval)
    knots = result.knots
    half = np.diff(knots)[:, None] / 2
    t = (knots[:-1, None] + half * (nodes + 1)).ravel()
    return float(np.sum((half * weights).ravel() * np.sum(result.sample(t).qddd ** 2, axis=1)))


def quintic_jerk_integral(spline: QuinticSpline) -> float:
    """Integral of the summed squared jerk of a quintic chain: Gauss-Legendre, exact (degree 4)."""
    nodes, weights = np.polynomial.legendre.leggauss(4)
    total = 0.0
    for a, b in zip(spline.knots[:-1], spline.knots[1:]):
        t = (a + b) / 2 + (b - a) / 2 * nodes
        total += float(((b - a) / 2 * weights) @ np.sum(spline(t, 3) ** 2, axis=1))
    return total
