"""Small builders the simulation tests share, and the plant step written with Pinocchio's ABA."""

import numpy as np
import pinocchio as pin

from planning.simulation.bodies import lumped_bodies
from planning.simulation.hydraulics import (HydraulicParameters, chamber_step,
                                            circuit_constants, cylinder_hydraulics)
from planning.simulation.linkage_table import linkage_table
from planning.simulation.multibody import build_model
from planning.simulation.plant import build_plant, initial_state, levers, soil_torques


def make_plant(machine, payload_kg=0.0, soil=None, friction=True, supply=None, **overrides):
    """(plant, nominal model, parameters, cylinders) as ``simulate`` builds them."""
    nominal = build_model(machine)
    model = build_model(machine, lumped_bodies(machine, payload_kg)) if payload_kg else nominal
    params = HydraulicParameters.from_machine(machine, **overrides)
    cylinders = cylinder_hydraulics(machine, params, nominal)
    plant = build_plant(machine, model, linkage_table(machine), params, cylinders, soil,
                        machine.extras.get("bucket_width_m", 0.0), friction, supply)
    return plant, nominal, params, cylinders


def state_of(plant, q, qd, pressures):
    """A plant state at the constant supply."""
    return initial_state(q, qd, pressures, plant.params.relief_pressure_pa)


def _accelerations(plant, q, w, forces):
    """Joint accelerations (rad/s^2) by ``pinocchio.aba`` under net cylinder ``forces`` (N) plus
    friction and soil."""
    params = plant.params
    _lengths, lever = levers(plant, *q)
    soil = soil_torques(plant, q, w) if plant.soil_resistance_per_depth > 0 else (0.0,) * 3
    tau = np.zeros(3)
    for j, c in enumerate(plant.cylinders):
        v = lever[j] * w[j]
        force = forces[j]
        if plant.friction:
            force -= c.coulomb * np.tanh(v / params.friction_smoothing_speed_mps) + c.viscous * v
        tau[j] = force * lever[j] + soil[j]
    return pin.aba(plant.model, plant.model.createData(), np.array(q, dtype=float),
                   np.array(w, dtype=float), tau)


def reference_step(plant, state, command, h, hydraulic=True):
    """One plant step as the compiled ``plant_steps`` takes it, written with loops, Pinocchio's
    ABA and the chamber model's ``chamber_step`` (slow; the oracle of the compiled step).
    Returns (new state array, relief mask)."""
    consts = circuit_constants(plant.params)
    beta, crack = plant.params.bulk_modulus_pa, plant.params.port_relief_pressure_pa
    q, w = np.array(state[:3]), np.array(state[3:6])
    pa, pb = list(state[6:12:2]), list(state[7:12:2])

    def forces(pa, pb):
        if not hydraulic:
            return list(command)
        return [c.piston_area * a - c.annulus_area * b
                for c, a, b in zip(plant.cylinders, pa, pb)]

    old_lengths = levers(plant, *q)[0]
    start_acc = _accelerations(plant, q, w, forces(pa, pb))
    half = w + 0.5 * h * start_acc
    q = q + h * half
    relief = 0
    if hydraulic:
        lengths = levers(plant, *q)[0]
        for j, c in enumerate(plant.cylinders):
            v, x = (lengths[j] - old_lengths[j]) / h, lengths[j] - plant.min_lengths[j]
            opening = c.valve_gain * abs(command[j])
            new_a = chamber_step(pa[j], pb[j], command[j] >= 0.0, opening, c.piston_area * v,
                                 h * beta / (c.dead_volume_piston + c.piston_area * x), consts)
            new_b = chamber_step(pb[j], pa[j], command[j] < 0.0, opening, -c.annulus_area * v,
                                 h * beta / (c.dead_volume_rod + c.annulus_area
                                             * (c.stroke - x)), consts)
            if max(new_a, new_b) > crack:
                relief |= 1 << j
            pa[j], pb[j] = new_a, new_b
    predicted = half + 0.5 * h * start_acc
    w = half + 0.5 * h * _accelerations(plant, q, predicted, forces(pa, pb))
    return state_of(plant, q, w, [pa[0], pb[0], pa[1], pb[1], pa[2], pb[2]]), relief
