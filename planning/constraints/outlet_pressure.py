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
from planning.constraints.compiled_rows import outlet_rows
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
        self.arguments = self._kernel_arguments()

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

    def _kernel_arguments(self):
        """``compiled_rows``' ``outlet`` (8, 3), ``outlet_scalars`` (7,) (the tangent at the
        reachable speed's load when both tables exist) and ``outlet_tables`` (2, 2, 3, K)."""
        vmax = ((self.limits.max_extend_speed, self.limits.max_retract_speed)
                if self.limits is not None else (np.full(3, np.inf),) * 2)
        c, params = self.circuit, self.circuit.params
        outlet = np.array([self.zero[True], self.zero[False], self.fast[True],
                           self.fast[False], *vmax, c.piston_area, c.annulus_area], dtype=float)
        reachable = None not in self.table.values()
        scalars = np.array([self.pressure, params.relief_pressure_pa, params.tank_pressure_pa,
                            params.valve_leakage_m3pspa, params.cylinder_leakage_m3pspa,
                            SLOPE_STEP, float(reachable)])
        tables = np.zeros((2, 2, 3, 1))
        if reachable:
            tables = np.array([[-self.table[way][1].T for way in (True, False)],
                               [self.table[way][0].T for way in (True, False)]])
        return outlet, scalars, np.ascontiguousarray(tables)

    def kernel_arguments(self, points: PathPoints):
        """(outlet, outlet_scalars, outlet_tables) of ``compiled_rows`` for ``points``: the
        tangent at the rod speed limit's load with ``points.tangent_at_speed_limit``."""
        outlet, scalars, tables = self.arguments
        if points.tangent_at_speed_limit and scalars[-1]:
            scalars = np.append(scalars[:-1], 0.0)
        return outlet, scalars, tables

    def rows(self, points: PathPoints) -> Rows:
        """The rows of the module docstring, compiled (``compiled_rows.outlet_rows``): the
        tangent's load L0 is the load against the motion at rest from the tightening side
        (retracting L = F <= upper, extending L = -F <= -lower), at least the load where w is
        the fastest the rod can move at that point, ``|c1| s'_max`` (m/s, s'_max the path speed
        the rod speed limits allow there; the rod speed limit's with
        ``tangent_at_speed_limit``), by linear interpolation in the table, and at most L_zero;
        the slope of w^2 there a central difference of ``SLOPE_STEP`` (one-sided where w is
        infinite below), never rising."""
        upper, lower = force_bounds(points, self.circuit, self.limits)
        a, b, bound, limit = outlet_rows(points.c1, upper.a, upper.b, upper.c, lower.b,
                                         lower.c, *self.kernel_arguments(points), points.own())
        return Rows(a, b, bound,
                    tuple(f"{name} cylinder force against its outlet chamber's relief"
                          for name in JOINTS)
                    + tuple(f"{name} rod speed against its outlet chamber's relief"
                            for name in JOINTS),
                    limit)

    def outlet_speeds(self, motion: RodMotion) -> np.ndarray:
        """(N, 3) the speed w (m/s) the outlet chamber allows each sample's rod at its force."""
        return self.circuit.outlet_speed(motion.velocity > 0, motion.force, self.pressure)

    def ratios(self, motion: RodMotion) -> np.ndarray:
        """|v| / w(L) of each moving sample (0 at rest); infinite where even rest is beyond the
        limit (w = 0): the ratio grows without bound as the load nears L_zero, so no finite
        value there would be the motion's peak (as ``ValveCapacity.ratios``)."""
        speed = np.abs(motion.velocity)
        allowed = self.outlet_speeds(motion)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(allowed > 0, speed / allowed, np.inf)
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
