"""The rod forces a motion needs, and their terms along a path q(s).

The net hydraulic force on cylinder j (N, positive pushes the rod out) that a motion needs is

    F_j = (tau_j(q, qd, qdd) - [J^T f_soil]_j) / (dL_j/dtheta_j) + F_c,j tanh(v_j / v_s) + b_j v_j

with ``tau`` the rigid-body inverse dynamics of the simulator's chain (``inverse.py``, payload
included), ``f_soil`` the digging force on the teeth by the simulator's soil law
(``planning.simulation.soil.tooth_forces``), and the seal friction of the simulator's cylinders
(smooth Coulomb plus viscous, ``hydraulics.py``); each cylinder moves one joint, so the map from
joint torques to rod forces (tau = J_L^T F) is diagonal. Along a path q(s) at rates (u, x) =
(s'', s'^2) the rigid part is linear in (u, x)::

    F_rigid = inertia u + quadratic x + static
    inertia = M(q) q_s / dL,  quadratic = (M(q) q_ss + C(q, q_s) q_s) / dL,  static = g(q) / dL

The soil force has the direction of the tooth velocity, fixed by the path, and a magnitude
k b h |v| / sqrt(|v|^2 + v_s^2): between 0 and the full k b h; ``soil`` is its rod force at the
full magnitude. Friction depends on sqrt(x); ``planning.constraints`` bounds both.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from planning.dynamics.inverse import ChainDynamics
from planning.dynamics.load import Load
from planning.kinematics.cylinders import cylinder_derivatives
from planning.machine.model import Machine
from planning.simulation.soil import tooth_forces


@dataclass(frozen=True)
class Circuit:
    """Each cylinder's hydraulic constants, (3,) each: areas (m^2), seal friction (``coulomb``
    N, ``viscous`` N s/m, smoothing speed m/s), the main relief pressure (Pa) and the open valve:
    the squared rod speed a fully open valve passes against net force F is
    ``open_speed2 + open_slope * F`` (m^2/s^2, m^2/(s^2 N)), extending and retracting; above
    ``inlet_speed2`` (m^2/s^2) an overrunning load would pull the inlet chamber below the tank
    (``hydraulics.inlet_speed_squared``). ``params``: the circuit's ``HydraulicParameters``,
    for the outlet chamber's pressure (``outlet_speed``)."""

    piston_area: np.ndarray
    annulus_area: np.ndarray
    coulomb: np.ndarray
    viscous: np.ndarray
    smoothing_speed: float
    relief_pressure: float
    extend_open_speed2: np.ndarray
    extend_open_slope: np.ndarray
    retract_open_speed2: np.ndarray
    retract_open_slope: np.ndarray
    extend_inlet_speed2: np.ndarray
    retract_inlet_speed2: np.ndarray
    params: object

    @property
    def extend_force(self) -> np.ndarray:
        """Force available extending: relief x piston area (N)."""
        return self.relief_pressure * self.piston_area

    @property
    def retract_force(self) -> np.ndarray:
        """Force available retracting: relief x annulus area (N, a magnitude)."""
        return self.relief_pressure * self.annulus_area

    def open_valve_speed2(self, velocity, force) -> np.ndarray:
        """Squared rod speed (m^2/s^2) the open valve passes in the direction of ``velocity``
        against ``force`` (N), (N, 3); 0 where it cannot move the rod that way at all."""
        extending = np.asarray(velocity) >= 0
        value = np.where(extending, self.extend_open_speed2 + self.extend_open_slope * force,
                         self.retract_open_speed2 + self.retract_open_slope * force)
        return np.maximum(value, 0.0)

    @property
    def port_relief_pressure(self) -> float:
        """Where the cylinder-port reliefs crack (Pa gauge)."""
        return self.params.port_relief_pressure_pa

    def outlet_speed(self, extending: bool, force, pressure: float) -> np.ndarray:
        """(N, 3) steady rod speed (m/s) above which the outlet chamber rises past ``pressure``
        (Pa) against ``force`` (N); inf: never, 0: even at rest (``hydraulics.
        outlet_limited_speed``, the one definition, here by its compiled arithmetic,
        ``compiled_rows.outlet_speed``: a plan's exact checks ask for it on thousands of
        samples)."""
        from planning.constraints.compiled_rows import outlet_speeds

        force = np.asarray(force, dtype=float)
        shape = np.broadcast_shapes(force.shape, np.shape(extending), self.piston_area.shape)
        p = self.params
        def flat(v, kind=float):
            return np.require(np.broadcast_to(v, shape), dtype=kind, requirements="CW").ravel()

        return outlet_speeds(flat(self.piston_area), flat(self.annulus_area), flat(force),
                             float(pressure), flat(extending, bool),
                             p.relief_pressure_pa, p.tank_pressure_pa, p.valve_leakage_m3pspa,
                             p.cylinder_leakage_m3pspa).reshape(shape)


@lru_cache(maxsize=8)
def circuit(machine: Machine) -> Circuit:
    """The simulator's cylinders (``hydraulics.machine_cylinders``) as the planners see them.

    The open valve's squared speed is the simulator's one definition of it
    (``hydraulics.open_valve_speed_squared``), linear in the load force: its two coefficients
    are read off it at two forces."""
    from planning.simulation.hydraulics import (HydraulicParameters, inlet_speed_squared,
                                                machine_cylinders, open_valve_speed_squared)

    params = HydraulicParameters.from_machine(machine)
    cylinders = machine_cylinders(machine)
    ps = params.relief_pressure_pa
    lines = []
    for extending in (True, False):
        far = np.array([(-c.piston_area if extending else c.annulus_area) * ps
                        for c in cylinders])
        at_zero = np.array([open_valve_speed_squared(c, params, 0.0, extending)
                            for c in cylinders])
        at_far = np.array([open_valve_speed_squared(c, params, f, extending)
                           for c, f in zip(cylinders, far)])
        lines.append((at_zero, (at_far - at_zero) / far))
    inlet = [np.array([inlet_speed_squared(c, params, extending) for c in cylinders])
             for extending in (True, False)]
    return Circuit(np.array([c.piston_area for c in cylinders]),
                   np.array([c.annulus_area for c in cylinders]),
                   np.array([c.coulomb for c in cylinders]),
                   np.array([c.viscous for c in cylinders]),
                   params.friction_smoothing_speed_mps, ps, *lines[0], *lines[1], *inlet,
                   params)


@dataclass(frozen=True)
class PathForces:
    """The rod-force terms of the module docstring at M points of a path, (M, 3) each (N per
    unit of u, of x, N, N), and ``tooth_rate`` (M,): the tooth speed per unit s' (m)."""

    inertia: np.ndarray
    quadratic: np.ndarray
    static: np.ndarray
    soil: np.ndarray
    tooth_rate: np.ndarray

    def stacked(self) -> np.ndarray:
        """(M, 13) columns: inertia, quadratic, static, soil, tooth rate."""
        return np.column_stack([self.inertia, self.quadratic, self.static, self.soil,
                                self.tooth_rate])

    @classmethod
    def from_stacked(cls, values: np.ndarray) -> "PathForces":
        return cls(values[:, 0:3], values[:, 3:6], values[:, 6:9], values[:, 9:12], values[:, 12])


@dataclass(frozen=True, eq=False)
class RodForceModel:
    """Required rod forces on ``machine`` carrying ``load``."""

    machine: Machine
    load: Load
    chain: ChainDynamics
    circuit: Circuit

    @classmethod
    def of(cls, machine: Machine, load: Load) -> "RodForceModel":
        return _model(machine, load)

    @property
    def soil_per_depth(self) -> float:
        """k b: digging resistance per metre of depth (N/m); 0 without soil."""
        soil = self.load.soil
        return (soil.specific_cutting_resistance_pa * self.machine.extras["bucket_width_m"]
                if soil is not None else 0.0)

    def soil_force(self, q, tip_velocity, smoothing_speed=None) -> np.ndarray:
        """(N, 2) digging force on the teeth (N) at tooth velocity ``tip_velocity`` (N, 2);
        ``smoothing_speed`` 0: the full resistance in that direction."""
        if self.load.soil is None:
            return np.zeros((np.shape(q)[0], 2))
        from planning.simulation.soil import SMOOTHING_SPEED
        tip = self.chain.tip_position(q)
        return tooth_forces(self.soil_per_depth, self.load.soil.normal_ratio,
                            -self.machine.o1_height, tip[:, 1], tip_velocity,
                            SMOOTHING_SPEED if smoothing_speed is None else smoothing_speed)

    def friction(self, rod_velocity) -> np.ndarray:
        """(N, 3) seal friction (N) the rods must overcome at ``rod_velocity`` (m/s)."""
        c = self.circuit
        return c.coulomb * np.tanh(rod_velocity / c.smoothing_speed) + c.viscous * rod_velocity

    def required(self, q, qd, qdd, lever=None) -> np.ndarray:
        """(N, 3) net hydraulic force (N, + extends) the motion (q, qd, qdd) needs; ``lever``
        (N, 3) dL/dtheta (m/rad) if the caller has it (default: the exact chain at ``q``)."""
        q, qd, qdd = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (q, qd, qdd))
        if lever is None:
            lever = cylinder_derivatives(self.machine, q)[1]
        soil = (None if self.load.soil is None
                else self.soil_force(q, self.chain.tip_velocity(q, qd)))
        tau = self.chain.torques(q, qd, qdd, soil)
        return tau / lever + self.friction(lever * qd)

    def path_terms(self, q, qs, qss, lever=None) -> PathForces:
        """The terms of the module docstring at (M, 3) path points q(s), q_s, q_ss; ``lever``
        (M, 3) dL/dtheta if the caller has it (default: the exact chain at ``q``)."""
        q, qs, qss = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (q, qs, qss))
        if lever is None:
            lever = cylinder_derivatives(self.machine, q)[1]
        zero = np.zeros_like(q)
        gravity = self.chain.torques(q, zero, zero)
        inertia = self.chain.torques(q, zero, qs) - gravity
        quadratic = self.chain.torques(q, qs, qss) - gravity
        direction = self.chain.tip_velocity(q, qs)
        if self.load.soil is None:      # no digging force: its torques are exactly nil
            soil = zero
        else:
            soil = (self.chain.torques(q, zero, zero, self.soil_force(q, direction, 0.0))
                    - gravity)
        return PathForces(inertia / lever, quadratic / lever, gravity / lever, soil / lever,
                          np.hypot(direction[:, 0], direction[:, 1]))

    def along_path(self, terms: PathForces, rod_velocity, sd, sdd) -> np.ndarray:
        """(N, 3) required force at path rates s' ``sd`` and s'' ``sdd`` (N,) from ``terms`` at
        the same points (the soil at its smoothed magnitude, friction exact)."""
        from planning.simulation.soil import SMOOTHING_SPEED
        sd, sdd = np.asarray(sd, dtype=float)[:, None], np.asarray(sdd, dtype=float)[:, None]
        speed = terms.tooth_rate[:, None] * sd
        fraction = speed / np.sqrt(speed**2 + SMOOTHING_SPEED**2)
        return (terms.inertia * sdd + terms.quadratic * sd**2 + terms.static
                + fraction * terms.soil + self.friction(rod_velocity))


@lru_cache(maxsize=32)
def _model(machine: Machine, load: Load) -> RodForceModel:
    return RodForceModel(machine, load, ChainDynamics.of(machine, load.payload_kg),
                         circuit(machine))
