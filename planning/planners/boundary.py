"""Boundary states that no duration can make feasible: one check for every method that takes them.

A joint velocity qd at a waypoint q gives each rod the velocity dL/dtheta qd whatever the plan's
duration, and with the acceleration qdd the rod acceleration d2L/dtheta2 qd^2 + dL/dtheta qdd; if
either alone reaches a rod limit (speed by direction, acceleration) or the pump flow, no plan
exists.
"""

from __future__ import annotations

import numpy as np

from planning.errors import Infeasible, InvalidProblem
from planning.kinematics.cylinders import cylinder_motion
from planning.machine.model import JOINTS, Machine
from planning.planners.problem import BoundaryState, RodLimits


def check_boundary_state(machine: Machine, waypoints: np.ndarray, boundary: BoundaryState,
                         limits: RodLimits, ratio: float) -> None:
    """``Infeasible`` naming the first boundary field that alone takes a rod past ``ratio`` of
    one of its limits (or the pump flow past ``ratio`` of its limit); ``InvalidProblem`` for a
    field that is not 3 finite numbers."""
    for name, q, qd, qdd in (("start", waypoints[0], boundary.start_velocity,
                              boundary.start_acceleration),
                             ("end", waypoints[-1], boundary.end_velocity,
                              boundary.end_acceleration)):
        for label, vector in (("velocity", qd), ("acceleration", qdd)):
            vector = np.asarray(vector, dtype=float)
            if vector.shape != (3,) or not np.all(np.isfinite(vector)):
                raise InvalidProblem(f"{name}_{label} must be 3 finite numbers",
                                     field=f"{name}_{label}")
        _length, velocity, acceleration = cylinder_motion(
            machine, np.asarray(q, dtype=float)[None], np.asarray(qd, dtype=float)[None],
            np.asarray(qdd, dtype=float)[None])
        velocity, acceleration = velocity[0], acceleration[0]
        extending = velocity >= 0
        speed_limit = np.where(extending, limits.max_extend_speed, limits.max_retract_speed)
        checks = [("velocity", j, abs(velocity[j]), speed_limit[j], "m/s",
                   "extend" if extending[j] else "retract") for j in range(3)]
        checks += [("acceleration", j, abs(acceleration[j]), limits.max_acceleration[j],
                    "m/s^2", "") for j in range(3)]
        for label, j, value, limit, unit, direction in checks:
            if value > limit * ratio:
                what = f"{direction} speed" if direction else label
                raise Infeasible(
                    f"{name}_{label}.{JOINTS[j]} alone gives the {JOINTS[j]} rod a {what} of "
                    f"{value:.4f} {unit}, at or over its limit {limit} {unit}: no duration helps",
                    field=f"{name}_{label}.{JOINTS[j]}", value=float(value), limit=float(limit))
        if limits.max_pump_flow is not None:
            flow = (np.maximum(velocity, 0.0) @ limits.piston_area
                    + np.maximum(-velocity, 0.0) @ limits.annulus_area)
            if flow > limits.max_pump_flow * ratio:
                raise Infeasible(
                    f"{name}_velocity alone draws a pump flow of {flow:.6f} m^3/s, at or over the "
                    f"limit {limits.max_pump_flow} m^3/s: no duration helps",
                    field=f"{name}_velocity", value=float(flow), limit=limits.max_pump_flow)
