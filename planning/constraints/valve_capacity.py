"""Valve capacity: the rod speed within what the fully open valve passes against the load.

By the simulator's orifice law (``planning.simulation.hydraulics``, read through
``rod_forces.circuit``) a fully open valve moves the rod at most at ``v_open(F)`` with
``v_open^2 = k + m F`` linear in the net force F (m < 0 extending, m > 0 retracting). The plan
keeps ``|v| <= VALVE_MARGIN v_open(F)``: ``c1^2 x <= VALVE_MARGIN^2 (k + m F)``, and F is linear
in (u, x) (``cylinder_force.force_bounds``, whose bound on the side that tightens this row is
used): one linear row per cylinder, planned exactly by TOPP-RA. A second row keeps the speed
below the inlet speed (``hydraulics.inlet_speed_squared``), where an overrunning load would pull
the inlet chamber below the tank pressure.
"""

from __future__ import annotations

import numpy as np

from planning.constraints.base import PathPoints, RodMotion, Rows
from planning.constraints.compiled_rows import valve_rows
from planning.constraints.cylinder_force import force_bounds
from planning.machine.model import JOINTS

VALVE_MARGIN = 0.9
"""Largest planned rod speed over the open valve's speed at that load, -: the rest is the
controller's to correct with."""


class ValveCapacity:
    name = "valve capacity"

    def __init__(self, circuit, limits, margin: float = VALVE_MARGIN) -> None:
        self.circuit, self.limits, self.margin = circuit, limits, margin
        self.valve = np.array([circuit.extend_open_speed2, circuit.extend_open_slope,
                               circuit.retract_open_speed2, circuit.retract_open_slope,
                               circuit.extend_inlet_speed2, circuit.retract_inlet_speed2],
                              dtype=float)     # (6, 3): ``compiled_rows``' ``valve``

    def rows(self, points: PathPoints) -> Rows:
        upper, lower = force_bounds(points, self.circuit, self.limits)
        # in each rod's direction (c1 >= 0 extending) the force bound that tightens the row
        # (compiled: ``compiled_rows.valve_rows``)
        a, b, bound = valve_rows(points.c1, upper.a, upper.b, upper.c, lower.b, lower.c,
                                 self.valve, self.margin**2)
        return Rows(a, b, bound, tuple(f"{name} valve capacity" for name in JOINTS)
                    + tuple(f"{name} valve inlet speed" for name in JOINTS))

    def open_speed(self, motion: RodMotion) -> np.ndarray:
        """(N, 3) rod speed (m/s) the open valve passes against the motion's forces, at most the
        inlet speed (an overrunning load beyond it would cavitate the inlet chamber)."""
        c = self.circuit
        inlet = np.where(motion.velocity >= 0, c.extend_inlet_speed2, c.retract_inlet_speed2)
        return np.sqrt(np.minimum(c.open_valve_speed2(motion.velocity, motion.force), inlet))

    def ratios(self, motion: RodMotion) -> np.ndarray:
        """|v| / (margin x the open valve's speed) of each moving sample (0 at rest); infinite
        where the open valve cannot move the rod that way at all against the force (its speed
        is 0): the ratio grows without bound as the force nears that edge, so no finite value
        there would be the motion's peak. (A force that far is beyond the relief force too,
        which ``constraints.worst`` names first.)"""
        speed = np.abs(motion.velocity)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = speed / (self.margin * self.open_speed(motion))
        return np.where(speed > 0, np.where(np.isfinite(ratio), ratio, np.inf), 0.0)

    def describe(self, motion: RodMotion, sample: int, column: int) -> str:
        return (f"{JOINTS[column]} rod speed {abs(motion.velocity[sample, column]):.4f} m/s "
                f"against {self.margin:g} x the "
                f"{self.open_speed(motion)[sample, column]:.4f} m/s the open valve passes at "
                f"{motion.force[sample, column]:.0f} N")
