"""What every limit takes and gives.

A limit is one object with two faces, like a toppra constraint that also checks:

- ``rows(points)``: linear rows in TOPP-RA's variables (u, x) = (s'', s'^2) at M points of a path,
  ``a u + b x <= bound`` with ``a``, ``b``, ``bound`` (M, R); R rows per point, fixed per limit.
  Where a limit is not linear in (u, x) (seal friction, the soil's smoothed magnitude) its rows
  bound the non-linear term from the safe side, so every motion that keeps the rows keeps the
  limit.
- ``ratios(motion)``: the limit evaluated exactly on a motion (rod velocity, acceleration and
  required force per sample), (N, R') value over limit, <= 1 within it; ``describe(motion)``
  names the worst sample in words.

A rest-to-rest time law stretched from 1 s to T has (u, x) = (u1, x1) / T^2, so the rows of any
limit give the shortest T of a law's shape in closed form (``shortest_stretch``): gravity and
soil sit in ``bound`` and do not scale, which is why a plan cannot always be made feasible by
slowing down (``bound < 0``: ``Infeasible`` at every speed).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from planning.constraints.compiled_rows import stretch_needs as compiled_needs
from planning.dynamics.rod_forces import PathForces


@dataclass(frozen=True)
class PathPoints:
    """A path at M points: rod velocity = ``c1`` s', rod acceleration = ``c2`` s'^2 + ``c1`` s''
    ((M, 3), m and m per unit s), and the required force's terms (None: no load planned)."""

    c1: np.ndarray
    c2: np.ndarray
    forces: PathForces | None = None
    known: list = field(default_factory=list, compare=False, repr=False)
    """What the limits derive from these points, kept while they live (``(key, value)``: the
    force bounds every dynamic limit's rows start from, ``cylinder_force.force_bounds``)."""
    tangent_at_speed_limit: bool = False
    """The outlet rows' tangent at the load where the outlet speed is the rod speed limit, not
    the point's reachable speed's (``outlet_pressure``): what an NLP's frozen rows take, as
    safe and smoother along the path (the reachable speed's load moves sharply where the rod
    that limits the path speed changes, which the rows frozen at an NLP's nodes do not follow)."""
    own_speed: np.ndarray | None = None
    """(M, 3) |rod speed| (m/s) of a plan at these points, or None: the rows' tangents (the seal
    friction's viscous bound, the outlet chamber's w(L)^2) are then taken there, where that
    plan is (``own_speeds``): rows as safe as any, and exact for that plan, so that a plan
    re-solved under them is held to the exact limits where it binds them."""

    friction_credit: bool = False
    """With ``own_speed``: the rows that seal friction eases count it at the own speed as a
    tangent (``compiled_rows._bounds``): no longer safe, a first-order model of the exact
    limits about that plan, for a search whose answer the exact limits then decide (LSPB's
    shape)."""

    def own(self) -> np.ndarray:
        """``own_speed`` for the compiled rows: (M, 3), or (0, 3) when none is given."""
        return (np.zeros((0, 3)) if self.own_speed is None
                else np.ascontiguousarray(self.own_speed, dtype=float))


@dataclass(frozen=True)
class Rows:
    """``a u + b x <= bound`` at M points, (M, R) each; ``labels`` (R,) name each row;
    ``limit`` (M, R), for rows that bound a force: the force (N, a magnitude) each row allows,
    which the bound was taken from (NaN elsewhere; None: no force rows), for messages."""

    a: np.ndarray
    b: np.ndarray
    bound: np.ndarray
    labels: tuple[str, ...]
    limit: np.ndarray | None = None

    @staticmethod
    def join(rows: list["Rows"]) -> "Rows":
        """The rows of several limits side by side."""
        limit = None
        if any(r.limit is not None for r in rows):
            limit = np.concatenate([np.full(r.bound.shape, np.nan) if r.limit is None
                                    else r.limit for r in rows], axis=1)
        return Rows(np.concatenate([r.a for r in rows], axis=1),
                    np.concatenate([r.b for r in rows], axis=1),
                    np.concatenate([r.bound for r in rows], axis=1),
                    tuple(label for r in rows for label in r.labels), limit)


@dataclass(frozen=True)
class RodMotion:
    """A motion in cylinder space at N samples, (N, 3) each: rod velocity (m/s), acceleration
    (m/s^2), required net force (N, + extends; None when no load is planned), and the tooth tip
    (N, 2) (m, for naming where a limit breaks)."""

    velocity: np.ndarray
    acceleration: np.ndarray
    force: np.ndarray | None = None
    tip: np.ndarray | None = None


@dataclass(frozen=True)
class Stretch:
    """The least time stretch ``factor`` (>= 0; a law at 1 s lasts ``factor`` s at the limit)
    of a law's shape under some rows, the row and point that set it, and ``impossible``: the
    (point, row) with the most negative bound (no speed satisfies it), or None."""

    factor: float
    point: int
    row: int
    impossible: tuple[int, int] | None


def stretch_needs(rows: Rows, u, x) -> np.ndarray:
    """(M, R): the least T^2 each row asks of a rest-to-rest law whose (u, x) at 1 s are ``u``,
    ``x`` (M,) at the rows' points, (a u + b x) / bound where a u + b x > 0 (else 0; infinite
    where the bound is not positive). Compiled (``compiled_rows.stretch_needs``)."""
    u, x = (np.require(np.broadcast_to(np.asarray(v, dtype=float), rows.a.shape[:1]),
                       requirements="W") for v in (u, x))
    return compiled_needs(rows.a, rows.b, rows.bound, u, x)


def shortest_stretch(rows: Rows, u, x) -> Stretch:
    """The shortest duration (s) of a rest-to-rest law whose (u, x) at 1 s are ``u``, ``x``
    (M,) at the rows' points: T^2 >= (a u + b x) / bound wherever a u + b x > 0."""
    short = rows.bound < 0
    impossible = None
    if short.any():
        point, row = np.unravel_index(int(np.argmin(rows.bound)), short.shape)
        impossible = (int(point), int(row))
    need = stretch_needs(rows, u, x)
    index = int(np.argmax(need))
    point, row = np.unravel_index(index, need.shape)
    return Stretch(float(np.sqrt(need.flat[index])), int(point), int(row), impossible)
