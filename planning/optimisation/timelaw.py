"""Piecewise-constant jerk: the exact piecewise-cubic motion the optimisers work with (numpy only).

A ``PiecewiseCubic`` has ``N`` intervals between ``N + 1`` strictly increasing knots (s); on each
interval the third derivative (the jerk) is constant, so value, first and second derivative are a
cubic, a quadratic and a linear function of the time since the interval's knot. The state at the
knots is obtained by exact triple integration from the initial state, so the object is one C2
function of time with no approximation anywhere. ``D`` columns are independent coordinates (the
three joints, or the single path parameter s); any unit u: u, u/s, u/s^2, u/s^3.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _read_only(array) -> np.ndarray:
    array = np.array(array, dtype=float)
    array.setflags(write=False)
    return array


class _Knotted:
    """What both piecewise laws read off their ``knots`` (N+1,) s, from 0."""

    @property
    def duration(self) -> float:
        """Last knot (s)."""
        return float(self.knots[-1])

    @property
    def steps(self) -> np.ndarray:
        """(N,) interval lengths (s)."""
        return np.diff(self.knots)


@dataclass(frozen=True)
class PiecewiseCubic(_Knotted):
    """C2 motion with constant jerk on each interval.

    ``knots`` (N+1,) s, from 0, strictly increasing; ``position``, ``velocity``, ``acceleration``
    (N+1, D) the state at the knots; ``jerk`` (N, D), constant on interval i = [knots[i],
    knots[i+1]]. Build it with ``integrate`` so that the knot states are consistent.
    """

    knots: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray

    @classmethod
    def integrate(cls, steps, position, velocity, acceleration, jerk) -> PiecewiseCubic:
        """Exact triple integration of ``jerk`` (N, D) over interval lengths ``steps`` (N,) s.

        ``position``, ``velocity``, ``acceleration`` are the (D,) initial state.
        """
        steps = np.asarray(steps, dtype=float)
        jerk = np.atleast_2d(np.asarray(jerk, dtype=float))
        if steps.ndim != 1 or steps.size != jerk.shape[0] or not np.all(steps > 0):
            raise ValueError("steps must be (N,) positive interval lengths, one per jerk row")
        count, width = jerk.shape
        p = np.empty((count + 1, width))
        v = np.empty_like(p)
        a = np.empty_like(p)
        p[0], v[0], a[0] = position, velocity, acceleration
        for i, (h, u) in enumerate(zip(steps, jerk)):
            p[i + 1] = p[i] + h * v[i] + h * h / 2 * a[i] + h**3 / 6 * u
            v[i + 1] = v[i] + h * a[i] + h * h / 2 * u
            a[i + 1] = a[i] + h * u
        knots = np.concatenate([[0.0], np.cumsum(steps)])
        return cls(_read_only(knots), _read_only(p), _read_only(v), _read_only(a),
                   _read_only(jerk))

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(value, 1st, 2nd, 3rd derivative) at times ``t`` (M,) s, each (M, D), exact.

        Times outside [0, duration] are clipped to it (as ``QuinticSpline`` does). At an interior
        knot the jerk is the right-hand one (of the interval that starts there).
        """
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.duration)
        i = np.clip(np.searchsorted(self.knots, t, side="right") - 1, 0, self.jerk.shape[0] - 1)
        return self.evaluate_in(i, t - self.knots[i])

    def evaluate_in(self, i, offset) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``evaluate`` on the intervals ``i`` (M,) at ``offset`` (M,) s from their start knots:
        the side of a knot a caller chose, whatever the rounding of a time next to it."""
        i = np.asarray(i, dtype=int)
        tau = np.asarray(offset, dtype=float)[:, None]
        p, v, a, u = self.position[i], self.velocity[i], self.acceleration[i], self.jerk[i]
        return (p + tau * (v + tau * (a / 2 + tau * u / 6)),
                v + tau * (a + tau * u / 2),
                a + tau * u,
                u.copy())

    def squared_jerk_integral(self) -> np.ndarray:
        """(D,) integral of jerk^2 over [0, duration] (u^2/s^5), exact."""
        return self.steps @ self.jerk**2

    def stretched(self, factor: float) -> PiecewiseCubic:
        """The same curve ``factor`` times slower: t -> factor t, so x^(k) scales by factor^-k."""
        return PiecewiseCubic.integrate(self.steps * factor, self.position[0],
                                        self.velocity[0] / factor,
                                        self.acceleration[0] / factor**2,
                                        self.jerk / factor**3)

    def dense_times(self, per_interval: int) -> np.ndarray:
        """Times (s): every knot and ``per_interval - 1`` evenly spaced points inside each
        interval."""
        fractions = np.arange(per_interval) / per_interval
        inner = (self.knots[:-1, None] + self.steps[:, None] * fractions).ravel()
        return np.concatenate([inner, self.knots[-1:]])


@dataclass(frozen=True)
class PiecewiseQuartic(_Knotted):
    """C3 motion with constant snap (fourth derivative) on each interval: the jerk is continuous
    and linear inside each interval, so a minimum-jerk optimum (a quadratic jerk where no limit
    binds) is followed to O(h^4) in the jerk integral rather than the O(h^2) of constant jerk.

    ``knots`` (N+1,) s; ``position``, ``velocity``, ``acceleration``, ``jerk`` (N+1, D) the state
    at the knots; ``snap`` (N, D), constant on interval i. Build it with ``integrate``.
    """

    knots: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    snap: np.ndarray

    @classmethod
    def integrate(cls, steps, position, velocity, acceleration, jerk, snap) -> PiecewiseQuartic:
        """Exact fourfold integration of ``snap`` (N, D) over interval lengths ``steps`` (N,) s
        from the (D,) initial ``position``, ``velocity``, ``acceleration`` and ``jerk``."""
        steps = np.asarray(steps, dtype=float)
        snap = np.atleast_2d(np.asarray(snap, dtype=float))
        if steps.ndim != 1 or steps.size != snap.shape[0] or not np.all(steps > 0):
            raise ValueError("steps must be (N,) positive interval lengths, one per snap row")
        # each state at a knot is the one before plus its interval's increment: cumulative sums,
        # the highest derivative first (one numpy pass each, not a Python loop over intervals)
        h = steps[:, None]
        u = snap

        def accumulated(start, increments):
            return np.concatenate([np.broadcast_to(np.asarray(start, dtype=float),
                                                   (1, snap.shape[1])),
                                   np.asarray(start, dtype=float) + np.cumsum(increments, axis=0)])

        j = accumulated(jerk, h * u)
        a = accumulated(acceleration, h * (j[:-1] + h * u / 2))
        v = accumulated(velocity, h * (a[:-1] + h * (j[:-1] / 2 + h * u / 6)))
        p = accumulated(position, h * (v[:-1] + h * (a[:-1] / 2 + h * (j[:-1] / 6 + h * u / 24))))
        knots = np.concatenate([[0.0], np.cumsum(steps)])
        return cls(_read_only(knots), *(_read_only(part) for part in (p, v, a, j)),
                   _read_only(snap))

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(value, 1st, 2nd, 3rd derivative) at times ``t`` (M,) s, each (M, D), exact; times
        outside [0, duration] are clipped to it."""
        t = np.clip(np.atleast_1d(np.asarray(t, dtype=float)), 0.0, self.duration)
        i = np.clip(np.searchsorted(self.knots, t, side="right") - 1, 0, self.snap.shape[0] - 1)
        tau = (t - self.knots[i])[:, None]
        p, v, a, j, u = (self.position[i], self.velocity[i], self.acceleration[i], self.jerk[i],
                         self.snap[i])
        return (p + tau * (v + tau * (a / 2 + tau * (j / 6 + tau * u / 24))),
                v + tau * (a + tau * (j / 2 + tau * u / 6)),
                a + tau * (j + tau * u / 2),
                j + tau * u)

    def squared_jerk_integral(self) -> np.ndarray:
        """(D,) integral of jerk^2 over [0, duration], exact (the jerk is linear per interval)."""
        left, right = self.jerk[:-1], self.jerk[1:]
        return self.steps @ ((left * left + left * right + right * right) / 3.0)

    def stretched(self, factor: float) -> PiecewiseQuartic:
        """The same curve ``factor`` times slower: t -> factor t, so x^(k) scales by factor^-k."""
        return PiecewiseQuartic.integrate(self.steps * factor, self.position[0],
                                          self.velocity[0] / factor,
                                          self.acceleration[0] / factor**2,
                                          self.jerk[0] / factor**3, self.snap / factor**4)

    def meeting(self, positions: dict, end_velocity, end_acceleration) -> PiecewiseQuartic:
        """The same law with the least change of its snaps (in the integral of the squared
        change) that makes it meet exactly (to rounding) the ``positions`` {knot index: (D,)}
        and, at its last knot, ``end_velocity`` and ``end_acceleration`` (D,): an optimiser
        meets them only to its tolerance (1e-9 to 2e-8 in the end velocity of a motion
        integrated from its start), and what is returned must meet them. Every state at a knot
        is linear in the snaps, so this is one least-norm solve, the same for every column."""
        count = self.snap.shape[0]
        unit = PiecewiseQuartic.integrate(self.steps, np.zeros(count), np.zeros(count),
                                          np.zeros(count), np.zeros(count), np.eye(count))
        knots = sorted(positions)
        rows = np.vstack([unit.position[knots], unit.velocity[-1:], unit.acceleration[-1:]])
        wanted = np.vstack([np.atleast_2d(np.asarray([positions[k] for k in knots], dtype=float))
                            .reshape(len(knots), -1),
                            np.reshape(end_velocity, (1, -1)),
                            np.reshape(end_acceleration, (1, -1))])
        miss = wanted - np.vstack([self.position[knots], self.velocity[-1:],
                                   self.acceleration[-1:]])
        scale = np.linalg.norm(rows, axis=1, keepdims=True)     # rows of one size (T^4..T^2)
        rows, miss = rows / scale, miss / scale
        weighted = rows / self.steps          # the change minimises sum h du^2
        change = weighted.T @ np.linalg.solve(weighted @ rows.T, miss)
        return PiecewiseQuartic.integrate(self.steps, self.position[0], self.velocity[0],
                                          self.acceleration[0], self.jerk[0],
                                          self.snap + change)

    dense_times = PiecewiseCubic.dense_times
