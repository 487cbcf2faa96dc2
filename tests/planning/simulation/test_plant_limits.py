"""A plant that cannot cheat: no chamber below the cavitation floor, bounded overshoot above the
port reliefs, and the flow-limited pump supply's oil balance and what it does to a plan made
without the pump-flow limit."""

import numpy as np
import pytest

from planning.planners import plan
from planning.planners.problem import JointPath, PlanProblem, RodLimits
from planning.simulation import simulate
from planning.simulation.hydraulics import CAVITATION_FLOOR_PA, HydraulicParameters, PumpSupply


@pytest.mark.parametrize("controller", ["pid", "paper_table1"])
@pytest.mark.parametrize("payload", [0.0, 200.0, 450.0])
@pytest.mark.parametrize("motion", ["digging", "short_move"])
def test_no_chamber_below_the_cavitation_floor_nor_far_past_its_relief(machine, request,
                                                                       controller, payload,
                                                                       motion):
    """Payloads up to a full bucket and the Table 1 gains (which oscillate on this plant), moved
    and then held for 1 s: the stiff make-up valves keep every chamber above the floor (absolute
    zero: gauge minus one atmosphere) and the port reliefs bound the overshoot to 1 MPa."""
    joints = request.getfixturevalue(motion).joints
    c = simulate(machine, joints, controller=controller, payload_kg=payload,
                 hold_time=1.0).cylinders
    params = HydraulicParameters.from_machine(machine)
    pressures = np.concatenate([c.pressure_piston, c.pressure_rod], axis=1)
    assert pressures.min() > CAVITATION_FLOOR_PA
    assert pressures.max() < params.port_relief_pressure_pa + 1e6


def _fast_boom_lift(machine, pump_limited: bool):
    """A boom lift at its shortest duration, planned with or without the pump-flow limit."""
    q = np.radians([[-10.0, -90.0, -60.0], [25.0, -90.0, -60.0]])
    limits = RodLimits.of(machine)
    if pump_limited:
        limits = RodLimits.of(machine, max_pump_flow=machine.extras["pump_flow_m3ps"])
    return plan(PlanProblem(machine, JointPath(q), limits), "quintic")


def test_the_pump_supply_balances_its_oil(machine):
    """Pumped volume = main relief volume + what the valves drew + the supply line's compressed
    oil (V_S / beta * change of p_S), over a run that empties and refills the line."""
    joints = _fast_boom_lift(machine, pump_limited=False).joints
    result = simulate(machine, joints, supply="pump", hold_time=1.0)
    pumped, relieved, drawn = result.supply_volumes
    supply = PumpSupply.from_machine(machine)
    params = HydraulicParameters.from_machine(machine)
    stored = supply.volume_m3 / params.bulk_modulus_pa * (result.supply_pressure[-1]
                                                          - result.supply_pressure[0])
    assert pumped == pytest.approx(supply.flow_m3ps * result.summary.simulated_time_s, rel=1e-9)
    assert pumped == pytest.approx(relieved + drawn + stored, rel=1e-3)
    assert drawn > 0.3 * pumped and relieved > 0.1 * pumped      # both really flowed
    assert result.supply_pressure.max() < params.relief_pressure_pa + 1e6


def test_a_plan_without_the_pump_limit_falls_short_and_one_with_it_holds(machine):
    """The same boom lift planned without the pump-flow limit asks for more oil than the pump
    gives: on the pump supply its supply pressure collapses and the boom lags; planned with the
    limit the supply holds and the boom stays within a millimetre."""
    fast = _fast_boom_lift(machine, pump_limited=False).joints
    slow = _fast_boom_lift(machine, pump_limited=True).joints
    params = HydraulicParameters.from_machine(machine)
    fast_pump = simulate(machine, fast, supply="pump")
    slow_pump = simulate(machine, slow, supply="pump")
    slow_ideal = simulate(machine, slow)
    assert fast_pump.supply_pressure.min() < 0.5 * params.relief_pressure_pa
    assert fast_pump.summary.max_abs_error[0] > 5 * slow_pump.summary.max_abs_error[0]
    assert slow_pump.supply_pressure.min() > 0.5 * params.relief_pressure_pa
    assert slow_pump.summary.max_abs_error[0] < 1e-3
    assert slow_ideal.summary.max_abs_error[0] < slow_pump.summary.max_abs_error[0]
