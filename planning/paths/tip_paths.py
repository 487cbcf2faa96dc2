"""Tooth-tip paths: pose (x m, y m, bucket angle psi rad) as a function of s in [0, 1].

Each path's ``pose(s)`` is written once against the backend operations, so ``s`` may be a numpy
array, a ``Jet`` (for exact derivatives with respect to s) or a CasADi expression. World frame:
origin at O1, x away from the machine, y up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import make_interp_spline

from planning.errors import InvalidProblem
from planning.kinematics.jet import Jet

Point = tuple[float, float]


@dataclass(frozen=True)
class LinePath:
    """The teeth on the straight segment from ``start`` to ``end`` (m), s the fraction of the way.

    The bucket angle moves linearly from ``bucket_angle[0]`` to ``bucket_angle[1]`` (rad);
    levelling keeps it constant.
    """

    start: Point
    end: Point
    bucket_angle: tuple[float, float]

    def pose(self, s):
        (x0, y0), (x1, y1) = self.start, self.end
        psi0, psi1 = self.bucket_angle
        return x0 + (x1 - x0) * s, y0 + (y1 - y0) * s, psi0 + (psi1 - psi0) * s


@dataclass(frozen=True)
class ParabolaPath:
    """A digging cut: y(u) = chord(u) - 4 depth u (1 - u), u the fraction of the way in x.

    ``depth`` (m) is how far the parabola sags below the chord from ``start`` to ``end`` at its
    middle; the bucket angle curls linearly in u from ``bucket_angle[0]`` to ``bucket_angle[1]``.
    """

    start: Point
    end: Point
    depth: float
    bucket_angle: tuple[float, float]

    def pose(self, u):
        (x0, y0), (x1, y1) = self.start, self.end
        psi0, psi1 = self.bucket_angle
        return (x0 + (x1 - x0) * u,
                y0 + (y1 - y0) * u - 4.0 * self.depth * u * (1.0 - u),
                psi0 + (psi1 - psi0) * u)


@dataclass(frozen=True, eq=False)
class SplinePath:
    """A quintic spline (C4) through tip waypoints [[x, y, psi], ...] (m, m, rad).

    Quintic so that the joint jerk stays continuous along the path. s is the cumulative chord
    length normalised to [0, 1], chords measured in (x, y, l3 psi) so a pure bucket rotation still
    advances s (l3 = |O3 tip|, how far a bucket turn moves the wrist). Natural end conditions
    (third and fourth derivatives zero). Not available to CasADi.
    """

    waypoints: np.ndarray
    bucket_length: float

    def __post_init__(self) -> None:
        points = np.asarray(self.waypoints, dtype=float)
        scaled = points * np.array([1.0, 1.0, self.bucket_length])
        chords = np.linalg.norm(np.diff(scaled, axis=0), axis=1)
        if np.any(chords < 1e-9):
            i = int(np.argmax(chords < 1e-9))
            raise InvalidProblem(
                f"tip waypoints {i} and {i + 1} are equal (within 1e-9 m, the bucket angle's "
                f"change counted at the bucket's length): every segment must move",
                field=f"path.waypoints.{i + 1}", value=points[i + 1].tolist(),
                limit=f"different from path.waypoints.{i} by 1e-9 m or more")
        knots = np.concatenate([[0.0], np.cumsum(chords)]) / chords.sum()
        object.__setattr__(self, "knots", knots)
        if len(points) == 2:      # a natural quintic through two points is a straight line
            spline = make_interp_spline(knots, points, k=1)
        else:
            natural = [(3, np.zeros(3)), (4, np.zeros(3))]
            spline = make_interp_spline(knots, points, k=5, bc_type=(natural, natural))
        object.__setattr__(self, "_spline", spline)

    @property
    def intervals(self) -> int:
        """Smooth pieces of the path: one per waypoint interval."""
        return len(self.waypoints) - 1

    def pose(self, s):
        spline = self._spline
        if isinstance(s, Jet):
            parts = [spline(s.v, order) if order <= spline.k else np.zeros(s.v.shape + (3,))
                     for order in range(4 if s.d4 is None else 5)]
            columns = [s.apply(*(part[..., k] for part in parts)) for k in range(3)]
            return tuple(columns)
        if type(s).__module__.startswith("casadi"):
            raise InvalidProblem("spline tip paths are not available to this method",
                                 field="path.interpolation")
        values = spline(np.asarray(s, dtype=float))
        return values[..., 0], values[..., 1], values[..., 2]
