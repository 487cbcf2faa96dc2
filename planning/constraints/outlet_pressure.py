"""Outlet chamber within its port relief: when a load pushes against the rod's motion (the boom
lowered with a full bucket), the outlet chamber carries that load plus what the supply pushes on
the inlet side, and can open its port relief while the net force is well within the main
relief's.

In steady motion the outlet chamber reaches ``PRESSURE_MARGIN`` x the port relief at a rod speed
``w(L)`` that falls with the load L against the motion (L = F retracting, -F extending): no speed
reaches it below a load L_free (the orifices alone split the pressures by the areas' cubes and
stay below), every speed at or above L_zero, and in between only a rod faster than w(L)
(``hydraulics.outlet_limited_speed``: the valve's leakage carries part of a slow rod's flow).
``w(L)^2`` is convex and falling there, so a tangent to it lies under it: at each point of the
path the plan keeps ``v^2 <= g0 + m (L - L0)``, the tangent at the point's load at rest L0, and
``L <= L_zero``. Every tangent is safe; the best is the one at the load where ``w`` is the
fastest the rod can move at that point, ``v_reach = |c1| s'_max`` (s'_max: the path speed the
rod speed limits allow there): for every speed up to it, that tangent allows more load than
one at a smaller load. So L0 is at least that load; where the rod barely moves (it reverses)
it is close to L_zero, and the load its inertia adds is not cut off at the rod speed limit's
tangent. An optimiser's frozen rows keep the tangent at the rod speed limit's load
(``PathPoints.tangent_at_speed_limit``); its dense re-check takes the reachable speed's. With L
bounded by ``cylinder_force.force_bounds`` from the tightening side both rows are linear in
(u, x). A rod at rest along the path (c1 = 0) has neither.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from planning.constraints.base import PathPoints, RodMotion, Rows
from planning.constraints.cylinder_force import force_bounds
from planning.machine.model import JOINTS

PRESSURE_MARGIN = 0.97
"""Largest planned steady outlet-chamber pressure over the port relief's cracking pressure, -
(17.07 MPa on the Boreks: the rest absorbs the controller's transients)."""
SLOPE_STEP = 10.0
"""N: the central difference step of the tangent's slope (w^2 varies over kN)."""
TABLE_POINTS = 257
"""Loads at which ``w`` is tabulated per rod and direction, from where it is the rod speed limit
to where it is 0, to find the load where it is a point's ``v_reach`` by linear interpolation
(continuous along the path; its error only moves the tangent point, and every tangent is safe)."""


class OutletPressure:
    name = "outlet pressure"

    def __init__(self, circuit, limits, margin: float = PRESSURE_MARGIN) -> None:
        self.circuit, self.limits = circuit, limits
        self.pressure = margin * circuit.port_relief_pressure
        self.margin = margin
        self.zero, self.fast = {}, {}   # per direction, (3,): L where w = 0 and w = v_max
        for extending in (True, False):
            vmax = (np.full(3, np.inf) if limits is None else
                    limits.max_extend_speed if extending else limits.max_retract_speed)
            zero, fast = _critical_loads(circuit.params, tuple(circuit.piston_area),
                                         tuple(circuit.annulus_area), self.pressure, extending,
                                         tuple(float(v) for v in vmax))
            self.zero[extending], self.fast[extending] = np.array(zero), np.array(fast)
        self.table = {extending: self._table(extending) for extending in (True, False)}

    def _table(self, extending: bool):
        """(loads, w) (K, 3) each, from the load where w is the rod speed limit to where it is
        0 (w falling), or None without finite rod speed limits."""
        fast, zero = self.fast[extending], self.zero[extending]
        if self.limits is None or not np.all(np.isfinite(fast) & np.isfinite(zero)):
            return None
        loads = fast + np.linspace(0.0, 1.0, TABLE_POINTS)[:, None] * (zero - fast)
        speeds = self.circuit.outlet_speed(np.full(loads.shape, extending),
                                           -loads if extending else loads, self.pressure)
        return loads, np.minimum.accumulate(speeds, axis=0)   # falling, round-off aside

    def _reach_load(self, extending: np.ndarray, c1: np.ndarray,
                    tangent_at_speed_limit: bool = False) -> np.ndarray:
        """(M, 3) the load (N) at which w is the fastest the rod can move at each point,
        ``|c1| s'_max`` (m/s), for each rod in its direction (interpolated in the table)."""
        lowest = self._critical(extending, self.fast)
        if tangent_at_speed_limit or None in self.table.values():
            return lowest
        vmax = np.where(extending, self.limits.max_extend_speed, self.limits.max_retract_speed)
        magnitude = np.abs(c1)
        with np.errstate(divide="ignore"):
            path_speed = np.min(np.where(magnitude > 0, vmax / magnitude, np.inf), axis=1,
                                keepdims=True)
        # a point where no rod moves (path_speed inf) has no rod to reach anything
        reach = np.minimum(magnitude * np.where(np.isfinite(path_speed), path_speed, 0.0), vmax)
        out = lowest.copy()
        for way in (True, False):
            loads, speeds = self.table[way]
            for j in range(3):
                rows = extending[:, j] == way
                out[rows, j] = np.interp(-reach[rows, j], -speeds[:, j], loads[:, j])
        return out

    def _critical(self, extending: np.ndarray, loads: dict) -> np.ndarray:
        """``loads[direction]`` (3,) picked per rod by ``extending`` (bool, (M, 3))."""
        return np.where(extending, loads[True], loads[False])

    def _tangent(self, extending: np.ndarray, load_at_rest: np.ndarray, lowest: np.ndarray):
        """(g0, m, L0, valid) of the tangent to w^2 at the points' loads, at least ``lowest``,
        (M, 3) each, for each rod in its direction (``extending``, bool (M, 3)); not valid
        where w is infinite there (w then drops straight to 0: the force row holds it)."""
        l0 = np.clip(load_at_rest, lowest, self._critical(extending, self.zero))
        loads = np.stack([l0, l0 + SLOPE_STEP, l0 - SLOPE_STEP])
        force = np.where(extending, -loads, loads)
        g0, up, down = self.circuit.outlet_speed(extending, force, self.pressure) ** 2
        valid = np.isfinite(g0)
        central = np.isfinite(down)
        with np.errstate(invalid="ignore"):
            slope = np.where(central, (up - down) / (2 * SLOPE_STEP), (up - g0) / SLOPE_STEP)
        slope = np.where(valid, np.minimum(slope, 0.0), 0.0)
        return np.where(valid, g0, 0.0), slope, l0, valid

    def rows(self, points: PathPoints) -> Rows:
        upper, lower = force_bounds(points, self.circuit, self.limits)
        retracting, extending = points.c1 < 0, points.c1 > 0
        # the load against the motion at rest, from the tightening side: retracting L = F <=
        # upper, extending L = -F <= -lower; one tangent per rod, in its direction
        g, m, l0, valid = self._tangent(extending, np.where(extending, -lower.c, upper.c),
                                        self._reach_load(extending, points.c1,
                                                         points.tangent_at_speed_limit))
        c1sq = points.c1**2
        retracting_row, extending_row = retracting & valid, extending & valid
        speed_a = np.where(retracting_row, -m * upper.a,
                           np.where(extending_row, m * lower.a, 0.0))
        speed_b = np.where(retracting_row, c1sq - m * upper.b,
                           np.where(extending_row, c1sq + m * lower.b, 0.0))
        speed_bound = np.where(retracting_row, g + m * (upper.c - l0),
                               np.where(extending_row, g - m * (lower.c + l0), 1.0))
        force_a = np.where(retracting, upper.a, np.where(extending, -lower.a, 0.0))
        force_b = np.where(retracting, upper.b, np.where(extending, -lower.b, 0.0))
        force_bound = np.where(retracting, self.zero[False] - upper.c,
                               np.where(extending, self.zero[True] + lower.c, 1.0))
        limit = np.where(retracting, self.zero[False], np.where(extending, self.zero[True],
                                                                np.nan))
        return Rows(np.concatenate([force_a, speed_a], axis=1),
                    np.concatenate([force_b, speed_b], axis=1),
                    np.concatenate([force_bound, speed_bound], axis=1),
                    tuple(f"{name} cylinder force against its outlet chamber's relief"
                          for name in JOINTS)
                    + tuple(f"{name} rod speed against its outlet chamber's relief"
                            for name in JOINTS),
                    np.concatenate([limit, np.full_like(limit, np.nan)], axis=1))

    def outlet_speeds(self, motion: RodMotion) -> np.ndarray:
        """(N, 3) the speed w (m/s) the outlet chamber allows each sample's rod at its force."""
        return self.circuit.outlet_speed(motion.velocity > 0, motion.force, self.pressure)

    def ratios(self, motion: RodMotion) -> np.ndarray:
        """|v| / w(L) of each moving sample (0 at rest); where even rest is beyond the limit
        (w = 0), L / L_zero instead, which is then at least 1 (finite, unlike |v| / 0)."""
        speed = np.abs(motion.velocity)
        allowed = self.outlet_speeds(motion)
        extending = motion.velocity > 0
        load = np.where(extending, -motion.force, motion.force)
        beyond = load / np.where(extending, self.zero[True], self.zero[False])
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(allowed > 0, speed / allowed, beyond)
        return np.where(speed > 0, ratio, 0.0)

    def describe(self, motion: RodMotion, sample: int, column: int) -> str:
        v = motion.velocity[sample, column]
        chamber, way = ("rod-side", "extending") if v > 0 else ("piston-side", "retracting")
        allowed = self.outlet_speeds(motion)[sample, column]
        return (f"{JOINTS[column]} rod {way} at {abs(v):.4f} m/s against "
                f"{abs(motion.force[sample, column]):.0f} N: its {chamber} chamber passes "
                f"{self.margin:g} x the port relief above {allowed:.4f} m/s")


@lru_cache(maxsize=32)
def _critical_loads(params, piston_area, annulus_area, pressure, extending, vmax):
    """Per cylinder (tuples): the load L_zero where w falls to 0 and the load where it falls to
    the rod speed limit ``vmax`` (N)."""
    from planning.simulation.hydraulics import outlet_limited_speed

    zero, fast = [], []
    for aa, ab, v in zip(piston_area, annulus_area, vmax):
        def speed(load, aa=aa, ab=ab):
            return float(outlet_limited_speed(aa, ab, params, -load if extending else load,
                                              pressure, extending))
        top = 10.0 * params.relief_pressure_pa * aa
        zero.append(_last_where(lambda load: speed(load) > 0, top))
        fast.append(_last_where(lambda load, v=v: speed(load) >= v, zero[-1]))
    return tuple(zero), tuple(fast)


def _last_where(holds, top: float) -> float:
    """The largest L in [0, top] (N) with ``holds(L)`` true, for a predicate true up to some L
    and false beyond (w falls with L): bisection to 1e-6 N; ``top`` if it holds there."""
    if holds(top):
        return top
    low, high = -top, top
    if not holds(low):
        return low
    for _ in range(80):
        middle = 0.5 * (low + high)
        if holds(middle):
            low = middle
        else:
            high = middle
        if high - low < 1e-6:
            break
    return low
