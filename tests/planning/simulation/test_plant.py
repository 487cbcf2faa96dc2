"""The plant integrator: the written-out loop against its readable twin, energy conservation of
the free chain, and convergence in the step."""

import numpy as np
import pinocchio as pin
import pytest

from planning.simulation.closed_loop import simulate
from planning.simulation.hydraulics import hold_pressures
from planning.simulation.plant import advance, levers, mechanical_energy, reference_step
from planning.simulation.soil import SOILS
from tests.planning.simulation.helpers import make_plant


def _hold_state(plant, nominal, params, cylinders, q, bump=0.0):
    gravity = pin.computeGeneralizedGravity(nominal, nominal.createData(), q)
    _lengths, lever = levers(plant, *q)
    state, command = [*q, 0.3, -0.2, 0.5], []
    for j, c in enumerate(cylinders):
        u, pa, pb = hold_pressures(params, c, 0.0, gravity[j] / lever[j])
        state += [pa + bump, pb - bump]
        command.append(u)
    return tuple(state), command


@pytest.mark.parametrize("case", ["hydraulic", "soil", "relief", "cavitation", "force"])
def test_written_out_step_equals_the_readable_step(machine, case):
    soil = SOILS["II"] if case == "soil" else None
    plant, nominal, params, cylinders = make_plant(machine, soil=soil)
    q = np.radians([-10.0, -60.0, -40.0]) if case == "soil" else np.radians([0.0, -90.0, -60.0])
    bump = {"relief": 9.5e6, "cavitation": -7.9e6}.get(case, 0.0)
    state, command = _hold_state(plant, nominal, params, cylinders, q, bump)
    command = {"hydraulic": [0.4, -0.3, 0.2], "soil": [0.5, 0.5, 0.5], "relief": [0.0] * 3,
               "cavitation": [-0.2, 0.3, 0.0], "force": [3e4, -1e4, 5e3]}[case]
    hydraulic = case != "force"
    for _ in range(3):
        fast, relief_fast, _cache = advance(plant, state, tuple(command), 1, 1e-3, hydraulic)
        slow, relief_slow = reference_step(plant, state, tuple(command), 1e-3, hydraulic)
        assert relief_fast == relief_slow
        assert np.allclose(fast, slow, rtol=1e-12, atol=1e-9), (np.array(fast) - slow)
        state = fast
    if case == "relief":
        assert relief_fast   # the kicked piston chambers went past the port reliefs


def test_free_swing_conserves_mechanical_energy(machine):
    """No actuation, no friction: 2 s of free fall and swing through a large arc."""
    plant, *_ = make_plant(machine, friction=False)
    state = (0.3, -1.2, -0.5, 0.0, 0.0, 0.0, *([0.0] * 6))
    start = mechanical_energy(plant, state)
    energies, kinetic, cache = [start], [], None
    for _ in range(200):
        state, _relief, cache = advance(plant, state, (0.0, 0.0, 0.0), 10, 1e-3, False, cache)
        energies.append(mechanical_energy(plant, state))
        q, v = np.array(state[:3]), np.array(state[3:6])
        kinetic.append(pin.computeKineticEnergy(plant.model, plant.model.createData(), q, v))
    drift = np.abs(np.array(energies) - start).max()
    assert max(kinetic) > 5000.0                   # it really swung (J)
    assert drift < 0.005 * abs(start)
    assert drift < 0.005 * max(kinetic)


def test_halving_the_plant_step_changes_the_tip_path_by_under_one_percent(machine, digging):
    coarse = simulate(machine, digging.joints, plant_step=1e-3, soil="II")
    fine = simulate(machine, digging.joints, plant_step=5e-4, soil="II")
    change = np.hypot(coarse.tip.actual_x - fine.tip.actual_x,
                      coarse.tip.actual_y - fine.tip.actual_y).max()
    error = np.hypot(fine.tip.error_x, fine.tip.error_y).max()
    assert change < 0.01 * error
    assert np.abs(coarse.cylinders.pressure_piston - fine.cylinders.pressure_piston).max() \
        < 0.01 * np.abs(fine.cylinders.pressure_piston).max()
