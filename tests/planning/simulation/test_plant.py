"""The plant integrator: the compiled step against its readable twin on Pinocchio's ABA, the
chain's compiled dynamics against Pinocchio, energy conservation of the free chain, and
convergence in the step."""

import numpy as np
import pinocchio as pin
import pytest

from planning.simulation.closed_loop import simulate
from planning.simulation.hydraulics import hold_pressures
from planning.simulation.bodies import lumped_bodies
from planning.simulation.chain import chain_parameters, forward_dynamics
from planning.simulation.multibody import build_model
from planning.simulation.plant import advance, levers, mechanical_energy, new_cache
from planning.simulation.soil import SOILS
from tests.planning.simulation.helpers import make_plant, reference_step, state_of


def _hold_state(plant, nominal, params, cylinders, q, bump=0.0):
    gravity = pin.computeGeneralizedGravity(nominal, nominal.createData(), q)
    _lengths, lever = levers(plant, *q)
    pressures, command = [], []
    for j, c in enumerate(cylinders):
        u, pa, pb = hold_pressures(params, c, 0.0, gravity[j] / lever[j])
        pressures += [pa + bump, pb - bump]
        command.append(u)
    return state_of(plant, q, [0.3, -0.2, 0.5], pressures), command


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
    opened = 0
    for _ in range(3):
        fast = state.copy()
        relief_fast = advance(plant, fast, command, 1, 1e-3, hydraulic)
        slow, relief_slow = reference_step(plant, state, command, 1e-3, hydraulic)
        assert relief_fast == relief_slow
        opened |= relief_fast
        assert np.allclose(fast, slow, rtol=1e-12, atol=1e-9), (fast - slow)
        state = fast
    if case == "relief":
        assert opened   # the kicked piston chambers went past the port reliefs


def test_compiled_chain_dynamics_is_pinocchios(machine):
    """forward_dynamics against pinocchio.aba on a loaded, mass-scaled chain at random states."""
    model = build_model(machine, lumped_bodies(machine, 300.0, np.array([1.1, 0.9, 1.2])))
    data, chain = model.createData(), chain_parameters(model)
    rng = np.random.default_rng(7)
    for _ in range(300):
        q, v, tau = rng.uniform(-3, 3, 3), rng.uniform(-2, 2, 3), rng.uniform(-3e4, 3e4, 3)
        expected = pin.aba(model, data, q, v, tau)
        got = np.array(forward_dynamics(chain, *q, *v, *tau))
        assert np.abs(got - expected).max() <= 1e-12 * max(1.0, np.abs(expected).max())


def test_free_swing_conserves_mechanical_energy(machine):
    """No actuation, no friction: 2 s of free fall and swing through a large arc."""
    plant, *_ = make_plant(machine, friction=False)
    state = state_of(plant, (0.3, -1.2, -0.5), (0.0, 0.0, 0.0), [0.0] * 6)
    start = mechanical_energy(plant, state)
    energies, kinetic, cache = [start], [], new_cache()
    for _ in range(200):
        advance(plant, state, (0.0, 0.0, 0.0), 10, 1e-3, False, cache)
        energies.append(mechanical_energy(plant, state))
        q, v = np.array(state[:3]), np.array(state[3:6])
        kinetic.append(pin.computeKineticEnergy(plant.model, plant.model.createData(), q, v))
    drift = np.abs(np.array(energies) - start).max()
    assert max(kinetic) > 5000.0                   # it really swung (J)
    assert drift < 0.005 * abs(start)
    assert drift < 0.005 * max(kinetic)


def test_halving_the_plant_step_changes_the_tip_path_by_under_one_percent(machine, digging):
    # (the feedforward planning for no soil, as when this bound was set: the test is the step's)
    coarse = simulate(machine, digging.joints, plant_step=1e-3, soil="II", planned_soil=None)
    fine = simulate(machine, digging.joints, plant_step=5e-4, soil="II", planned_soil=None)
    change = np.hypot(coarse.tip.actual_x - fine.tip.actual_x,
                      coarse.tip.actual_y - fine.tip.actual_y).max()
    error = np.hypot(fine.tip.error_x, fine.tip.error_y).max()
    assert change < 0.01 * error
    assert np.abs(coarse.cylinders.pressure_piston - fine.cylinders.pressure_piston).max() \
        < 0.01 * np.abs(fine.cylinders.pressure_piston).max()


def test_everything_compiled_lives_in_the_kernel():
    """numba caches a compiled function keyed on its own file: a compiled caller elsewhere would
    keep a stale copy of a callee after the callee's file changed. So no compiled function is
    defined outside ``kernel.py`` (the modules re-export the kernel's)."""
    import importlib
    import pkgutil

    from numba.core.registry import CPUDispatcher

    import planning.simulation as package

    for info in pkgutil.iter_modules(package.__path__):
        module = importlib.import_module(f"planning.simulation.{info.name}")
        for name, value in vars(module).items():
            if isinstance(value, CPUDispatcher):
                assert value.py_func.__module__ == "planning.simulation.kernel", (info.name, name)
