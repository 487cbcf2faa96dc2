"""The simulator against answers recorded before its rewrite (``record_fixture.py``): where the
maths is unchanged, the same simulations to 1e-9 of each quantity's scale."""

import numpy as np
import pytest

from planning.simulation import simulate
from planning.trajectory import JointTrajectory
from tests.planning.simulation.record_fixture import CASES, FIXTURE, STRIDE

RECORDED_VALVES = {"makeup_gain_m3pspa": 1.0e-9, "port_relief_gain_m3pspa": 1.0e-9}
"""m^3/(s Pa): the make-up and port relief valves' gains in the machine file when the answers
were first recorded (the Table 1 case opened them then; the stiffer valves since are a change of
the plant, not of the code)."""


@pytest.fixture(scope="module")
def recorded():
    with np.load(FIXTURE) as data:
        return dict(data)


@pytest.mark.parametrize("case", sorted(CASES))
def test_same_simulation_as_recorded(machine, recorded, case):
    plan_name, options = CASES[case]
    joints = JointTrajectory(*(recorded[f"plan_{plan_name}_{f}"]
                               for f in ("t", "q", "qd", "qdd", "qddd")))
    options = dict(options)
    options["hydraulics"] = {**options.get("hydraulics", {}), **RECORDED_VALVES}
    result = simulate(machine, joints, **options)
    c = result.cylinders
    got = {"q": result.joints.actual, "rod_speed": c.velocity_actual,
           "pressure": np.concatenate([c.pressure_piston, c.pressure_rod], axis=1),
           "command": c.command}
    for name, value in got.items():
        want = recorded[f"{case}_{name}"]
        np.testing.assert_allclose(value[::STRIDE], want, rtol=0,
                                   atol=1e-9 * np.abs(want).max(), err_msg=f"{case} {name}")
    np.testing.assert_array_equal(result.summary.relief_opened, recorded[f"{case}_relief"])
    np.testing.assert_allclose(result.summary.valve_saturated_fraction,
                               recorded[f"{case}_saturated"], atol=1e-12)
