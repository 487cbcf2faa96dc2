"""The plant: rigid-body chain, linkage, cylinders, supply and soil, stepped by compiled code.

State, one float array (``STATE_SIZE``): joint angles q0..q2 (rad), joint rates w0..w2 (rad/s),
the chamber pressures pA, pB of boom, stick and bucket (Pa), then the supply pressure p_S (Pa;
constant at the main relief for the constant-pressure supply, a state for the pump). Forces:
cylinder ``F_j = A_A p_A - A_B p_B - F_c tanh(v/v_s) - b v`` (hydraulic) or the held command
minus friction (ideal force actuator), as joint torques by virtual work ``tau_j = F_j
dL_j/dtheta_j``, plus the digging force on the tooth through the tip Jacobian ``J^T F``;
``qdd`` by the chain's forward dynamics (``chain.forward_dynamics``, the Pinocchio model's
numbers). Each fixed step ``h`` (velocity Verlet with the hydraulics between its half steps):

1. ``qd += h/2 qdd``, ``q += h qd``;
2. lengths and levers at the new angles from the linkage table;
3. for the pump, the supply pressure by a linearly implicit step of ``dp_S/dt = beta / V_S (Q_pump
   - Q_valves(p_S) - Q_relief(p_S))`` at the chambers' pressures (``hydraulics.supply_step``);
   then each chamber pressure by ``hydraulics.chamber_step`` (linearly implicit Euler on ``dp/dt
   = beta / V (Q(p) -+ A v)``, Newton where a relief or make-up valve opens), with ``v`` the
   rod's mean speed over the step (its length change over h, so the oil volume balance is
   exact). The valve's flow-pressure slope, the laminar orifice core and the make-up valves are
   stiff (time constants well below 1 ms); the implicit step is stable for all of them;
4. forces at the new state with the rate predicted to the step's end (``qd + h/2 qdd_old``, for
   friction, soil and the Coriolis terms), ``qdd`` from the dynamics, ``qd += h/2 qdd``.

The mechanics are second order: a free swing of the chain keeps its energy to about 1e-4 over
2 s at h = 1 ms; the pressures are first order, which the tests bound by halving h.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from planning.machine.model import Machine
from planning.simulation.chain import chain_parameters
from planning.simulation.hydraulics import (CylinderHydraulics, HydraulicParameters, PumpSupply,
                                            circuit_constants)
from planning.simulation.kernel import plant_steps, table_lever, tooth_torques
from planning.simulation.linkage_table import LinkageTable
from planning.simulation.soil import Soil

STATE_SIZE = 13
"""(q0, q1, q2, w0, w1, w2, pA0, pB0, pA1, pB1, pA2, pB2, p_S)."""

CACHE_SIZE = 10
"""(L0, L1, L2, dL0, dL1, dL2, qdd0, qdd1, qdd2, valid) at the state: what a step carries."""

TOTALS_SIZE = 3
"""Volumes (m^3) summed over the steps: pump delivery, main relief flow, the valves' draw."""


@dataclass(frozen=True)
class Plant:
    """What the integrator needs: the plant's Pinocchio ``model``, the linkage ``table``,
    hydraulic ``params`` and ``cylinders``, the fully retracted lengths (m), the segment lengths
    (m), the ground height (m, world y), the digging resistance per metre of depth ``k b`` (N/m;
    0 without soil) and its normal ratio, whether cylinder friction acts, and the ``supply``
    (``None``: constant pressure at the main relief). ``kernel`` holds the same as the arrays and
    tuples ``kernel.plant_steps`` takes after its ``totals``, in its order."""

    model: pin.Model
    table: LinkageTable
    params: HydraulicParameters
    cylinders: tuple[CylinderHydraulics, ...]
    min_lengths: tuple[float, float, float]
    segments: tuple[float, float, float]
    ground_y: float
    soil_resistance_per_depth: float = 0.0
    soil_normal_ratio: float = 0.0
    friction: bool = True
    supply: PumpSupply | None = None
    kernel: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        tables, heads = self.table.stacked
        cylinders = np.array([(c.piston_area, c.annulus_area, c.stroke, c.dead_volume_piston,
                               c.dead_volume_rod, c.coulomb if self.friction else 0.0,
                               c.viscous if self.friction else 0.0, c.valve_gain)
                              for c in self.cylinders])
        soil = (self.soil_resistance_per_depth, self.soil_normal_ratio, self.ground_y,
                *self.segments)
        pump = (0.0, 0.0, 0.0, 0.0) if self.supply is None else self.supply.constants(self.params)
        object.__setattr__(self, "kernel", (
            chain_parameters(self.model), tables, heads, cylinders,
            circuit_constants(self.params), 1.0 / self.params.friction_smoothing_speed_mps,
            tuple(float(v) for v in self.min_lengths), soil, pump))


def build_plant(machine: Machine, model: pin.Model, table: LinkageTable,
                params: HydraulicParameters, cylinders: tuple[CylinderHydraulics, ...],
                soil: Soil | None = None, bucket_width: float = 0.0,
                friction: bool = True, supply: PumpSupply | None = None) -> Plant:
    """A ``Plant`` for ``machine`` with rigid body ``model`` (payload and mass errors included)."""
    return Plant(model, table, params, cylinders,
                 tuple(float(v) for v in machine.min_lengths), machine.segment_lengths,
                 -machine.o1_height,
                 soil.specific_cutting_resistance_pa * bucket_width if soil else 0.0,
                 soil.normal_ratio if soil else 0.0, friction, supply)


def initial_state(q, qd, pressures, supply_pressure: float) -> np.ndarray:
    """A ``STATE_SIZE`` state from angles, rates, the six chamber pressures and p_S."""
    return np.array([*q, *qd, *pressures, supply_pressure], dtype=float)


def new_cache() -> np.ndarray:
    """An empty step cache (the first step computes the accelerations)."""
    return np.zeros(CACHE_SIZE)


def advance(plant: Plant, state: np.ndarray, command, steps: int, h: float,
            hydraulic: bool = True, cache: np.ndarray | None = None,
            totals: np.ndarray | None = None) -> int:
    """``plant_steps`` on ``plant``: updates ``state`` (and ``cache``, ``totals``) in place;
    returns the port-relief bit mask."""
    cache = new_cache() if cache is None else cache
    totals = np.zeros(TOTALS_SIZE) if totals is None else totals
    return plant_steps(state, np.asarray(command, dtype=float), steps, h, hydraulic, cache,
                       totals, *plant.kernel)


def levers(plant: Plant, q0: float, q1: float, q2: float):
    """((L0, L1, L2), (dL0, dL1, dL2)) from the table: lengths (m) and levers (m/rad)."""
    _chain, tables, heads, *_rest = plant.kernel
    out = [table_lever(tables, heads, j, float(q)) for j, q in enumerate((q0, q1, q2))]
    return tuple(o[0] for o in out), tuple(o[1] for o in out)


def soil_torques(plant: Plant, q, qd) -> tuple[float, float, float]:
    """Joint torques (N m) of the plant's digging force at angles ``q`` (rad), rates ``qd``."""
    return tooth_torques(plant.kernel[7], *(float(v) for v in q), *(float(v) for v in qd))


def mechanical_energy(plant: Plant, state) -> float:
    """Kinetic plus potential energy of the rigid chain (J), potential zero at O1's height."""
    q = np.array(state[:3], dtype=float)
    v = np.array(state[3:6], dtype=float)
    data = plant.model.createData()
    kinetic = pin.computeKineticEnergy(plant.model, data, q, v)
    potential = pin.computePotentialEnergy(plant.model, data, q)
    return float(kinetic + potential)
