"""Valve, chambers and oil column: the orifice law, the valve sizing and its inverse, steady
states, and the oil-column frequencies against a simulated free oscillation."""

import math

import numpy as np
import pinocchio as pin
import pytest

from planning.errors import InvalidModel, InvalidProblem
from planning.simulation.hydraulics import (HydraulicParameters, chamber_flow, chamber_flows,
                                            circuit_constants, hold_pressures,
                                            hydraulic_stiffness, machine_cylinders,
                                            inlet_speed_squared, oil_column,
                                            open_valve_speed_squared, orifice,
                                            valve_command)
from planning.simulation.plant import advance, levers, new_cache
from tests.planning.simulation.helpers import make_plant, state_of


def test_orifice_law_is_odd_and_c1_at_the_laminar_join():
    lam = 1e5
    for dp in (lam, -lam):
        inside, outside = orifice(dp * (1 - 1e-12), lam), orifice(dp * (1 + 1e-12), lam)
        assert inside[0] == pytest.approx(outside[0], rel=1e-9)
        assert inside[1] == pytest.approx(outside[1], rel=1e-9)
    for dp in (3e3, 4e4, 2e6):
        assert orifice(-dp, lam)[0] == -orifice(dp, lam)[0]
    assert orifice(9e6, lam)[0] == 3000.0


def test_chamber_flow_slope_is_its_derivative(machine):
    _plant, _nominal, params, cylinders = make_plant(machine)
    c = circuit_constants(params)
    for p in (-2e5, 1e5, 3e6, 15.95e6, 16.05e6, 18e6):
        for to_supply in (True, False):
            for opening in (0.0, 3e-7):
                q, dq = chamber_flow(p, 4e6, to_supply, opening, c)
                step = 1.0
                numeric = (chamber_flow(p + step, 4e6, to_supply, opening, c)[0]
                           - chamber_flow(p - step, 4e6, to_supply, opening, c)[0]) / (2 * step)
                assert dq == pytest.approx(numeric, rel=1e-5, abs=1e-16)


def test_a_fully_open_valve_gives_the_rated_speed_at_the_sizing_load(machine):
    _plant, _nominal, params, cylinders = make_plant(machine)
    rated = params.valve_rated_speed_mps
    for cyl in cylinders:
        # 1 % below the rated speed the valve is open about 99 % (the leaks take a little flow)
        u, pa, pb = hold_pressures(params, cyl, 0.99 * rated, cyl.sizing_force)
        assert 0.985 < u < 1.0
        qa, _qb = chamber_flows(params, cyl, u, pa, pb)
        assert qa == pytest.approx(cyl.piston_area * 0.99 * rated, rel=1e-9)
        assert cyl.piston_area * pa - cyl.annulus_area * pb == pytest.approx(cyl.sizing_force,
                                                                             abs=1e-3)
        # and the rated speed itself is just out of reach with the leaks
        with pytest.raises(InvalidProblem, match="too little flow"):
            hold_pressures(params, cyl, 1.01 * rated, cyl.sizing_force)


@pytest.mark.parametrize("extending", [True, False])
def test_open_valve_speed_is_the_fully_open_steady_state_at_any_load(machine, extending):
    """The valve capacity against the full chamber model (leaks, laminar core) in steady state,
    solved by Newton and bracketing: 0.97 of the capacity needs the valve 95-100 % open (the
    leaks take the rest), at loads from helping (inlet still above tank) to 90 % of what the
    supply can hold; an overrunning load beyond the inlet bound drops the inlet below tank."""
    params = HydraulicParameters.from_machine(machine)
    ps, pt = params.relief_pressure_pa, params.tank_pressure_pa
    for cyl in machine_cylinders(machine):
        aa, ab = cyl.piston_area, cyl.annulus_area
        stall = aa * ps - ab * pt if extending else -(ab * ps - aa * pt)
        inlet = inlet_speed_squared(cyl, params, extending)
        for fraction in (-0.2, 0.0, 0.5, 0.9):
            force = fraction * stall
            capacity = open_valve_speed_squared(cyl, params, force, extending)
            assert capacity < inlet
            speed = math.sqrt(capacity) * (0.97 if extending else -0.97)
            u, pa, pb = hold_pressures(params, cyl, speed, force)
            assert 0.95 < abs(u) < 1.0 and (u > 0) == extending
            assert min(pa, pb) > pt
        # a load pulling harder: extending, at the inlet bound's speed the inlet chamber is
        # below tank; retracting, that load would need the piston side past its port relief
        at_zero = open_valve_speed_squared(cyl, params, 0.0, extending)
        slope = open_valve_speed_squared(cyl, params, 1.0, extending) - at_zero
        pull = (1.1 * inlet - at_zero) / slope
        if extending:
            _u, pa, _pb = hold_pressures(params, cyl, 0.99 * math.sqrt(inlet), pull)
            assert pa < pt
        else:
            assert pull / aa > params.port_relief_pressure_pa
        # linear in the force; none left at the stall force
        assert open_valve_speed_squared(cyl, params, stall, extending) == pytest.approx(
            0.0, abs=1e-15)
        forces = np.array([-0.3, 0.2, 0.7]) * stall
        values = open_valve_speed_squared(cyl, params, forces, extending)
        assert np.allclose(np.diff(values) / np.diff(forces),
                           (values[1] - values[0]) / (forces[1] - forces[0]), rtol=1e-9)


def test_feedforward_inverse_matches_the_steady_state_of_the_valve(machine):
    """valve_command (turbulent law, no leaks) against the full steady state with the leaks."""
    _plant, _nominal, params, cylinders = make_plant(machine)
    for cyl in cylinders:
        for speed in (-0.3, -0.05, 0.05, 0.3):
            for force in (-5e3, 2e4, 5e4):
                u_ff, saturated = valve_command(cyl, params, speed, force)
                if saturated:
                    continue
                u, _pa, _pb = hold_pressures(params, cyl, speed, force)
                assert u == pytest.approx(u_ff, rel=0.03, abs=2e-3)


def test_impossible_loads_are_reported(machine):
    _plant, _nominal, params, cylinders = make_plant(machine)
    boom = cylinders[0]
    with pytest.raises(InvalidProblem, match="boom cylinder cannot deliver .* MPa"):
        hold_pressures(params, boom, 0.0, 1.2 * boom.piston_area * params.relief_pressure_pa)


def test_oil_column_frequencies_match_a_simulated_free_oscillation(machine):
    """Closed valve at the hold state, a pressure kick in one chamber, no friction: the spectrum
    of the joint motion peaks at the chain's coupled oil-column modes."""
    plant, nominal, params, cylinders = make_plant(machine, friction=False)
    q0 = np.radians([0.0, -90.0, -60.0])
    gravity = pin.computeGeneralizedGravity(nominal, nominal.createData(), q0)
    _lengths, lever = levers(plant, *q0)
    holds = [hold_pressures(params, c, 0.0, gravity[j] / lever[j])
             for j, c in enumerate(cylinders)]
    predicted = oil_column(machine, nominal, params, cylinders, q0)
    h, steps = 2.5e-4, 8000
    found = []
    for kicked in range(3):
        pressures = []
        for j, (_u, pa, pb) in enumerate(holds):
            pressures += [pa + (2e5 if j == kicked else 0.0), pb]
        state, cache, path = state_of(plant, q0, (0.0, 0.0, 0.0), pressures), new_cache(), []
        command = [u for u, _a, _b in holds]
        for _ in range(steps):
            advance(plant, state, command, 1, h, True, cache)
            path.append(state[kicked])
        y = np.array(path) - np.mean(path)
        spectrum = np.abs(np.fft.rfft(y * np.hanning(steps), n=2**18))
        frequency = np.fft.rfftfreq(2**18, h)
        found.append(frequency[1 + np.argmax(spectrum[1:])])
    # kicking each cylinder excites mostly one mode: the boom the lowest, the bucket the highest
    assert found[0] == pytest.approx(predicted.coupled_hz[0], rel=5e-3)
    assert found[2] == pytest.approx(predicted.coupled_hz[2], rel=5e-3)
    assert predicted.coupled_hz[1] in [pytest.approx(f, rel=5e-3) for f in found]
    assert np.all(predicted.damping_ratio < 0.05)   # barely damped with a closed valve


def test_stiffness_is_the_two_oil_springs_in_parallel(machine):
    _plant, _nominal, params, cylinders = make_plant(machine)
    c = cylinders[0]
    x = 0.3
    va, vb = c.dead_volume_piston + c.piston_area * x, c.dead_volume_rod + c.annulus_area * (
        c.stroke - x)
    expected = params.bulk_modulus_pa * (c.piston_area**2 / va + c.annulus_area**2 / vb)
    assert hydraulic_stiffness(params, c, x) == pytest.approx(expected)


def test_parameters_come_from_the_machine_file_and_are_checked(machine):
    params = HydraulicParameters.from_machine(machine)
    assert params.relief_pressure_pa == 16e6
    assert HydraulicParameters.from_machine(machine, bulk_modulus_pa=1.5e9).bulk_modulus_pa \
        == 1.5e9
    with pytest.raises(InvalidProblem, match="unknown hydraulic parameters"):
        HydraulicParameters.from_machine(machine, bulk_modulus=1.5e9)
    with pytest.raises(InvalidProblem, match="dead_volume_m3"):
        HydraulicParameters.from_machine(machine, dead_volume_m3=-1.0)
    stripped = type(machine).__new__(type(machine))
    for name in machine.__dataclass_fields__:
        object.__setattr__(stripped, name, getattr(machine, name))
    object.__setattr__(stripped, "extras", {"relief_pressure_pa": 16e6})
    with pytest.raises(InvalidModel, match="tank_pressure_pa"):
        HydraulicParameters.from_machine(stripped)
    assert math.isfinite(params.bulk_modulus_pa)
