"""The digital PID of equation (22): difference equations against the transfer function,
anti-windup, the gain sets, and why the default gains are not Table 1's."""

import numpy as np
import pytest
from scipy.signal import dimpulse

from planning.errors import InvalidProblem
from planning.simulation import tuning
from planning.simulation.controller import (DEFAULT_GAINS, GAIN_SETS, PAPER_TABLE1, TUNED,
                                            Controller, PidGains, pid_update,
                                            resolve_controller)


def _transfer_function(kp, ki, kd, n, ts):
    """Numerator and denominator of (22) over (z - 1)(z - 1 + N Ts), highest power first."""
    z1 = np.array([1.0, -1.0])
    filt = np.array([1.0, -1.0 + n * ts])
    num = (kp * np.polymul(z1, filt) + np.concatenate([[0.0], ki * ts * filt])
           + kd * np.polymul(z1, z1))
    return num, np.polymul(z1, filt)


@pytest.mark.parametrize("j", [0, 1, 2])
def test_difference_equations_realise_equation_22(j):
    g, ts = PAPER_TABLE1, 0.005
    num, den = _transfer_function(g.kp[j], g.ki[j], g.kd[j], g.n[j], ts)
    _t, (expected,) = dimpulse((num, den, ts), n=40)
    integral = derivative = last = 0.0
    out = []
    for k in range(40):
        error = 1.0 if k == 0 else 0.0
        c, integral, derivative = pid_update(g.kp[j], g.ki[j], g.kd[j], g.n[j], ts, integral,
                                             derivative, last, error, 0.0, 1e9, False)
        last = error
        out.append(c)
    assert np.allclose(out, expected[:, 0], rtol=1e-12, atol=1e-12)


def test_integrator_does_not_wind_up_into_a_saturated_valve():
    integral = derivative = 0.0
    for _ in range(50):
        _c, integral, derivative = pid_update(1.0, 10.0, 0.0, 100.0, 0.005, integral,
                                              derivative, 0.01, 0.01, 1.0, 1.0, False)
    assert integral == 0.0
    for _ in range(50):   # the other way is allowed, and clamped at the rod speed limit
        _c, integral, derivative = pid_update(1.0, 1e4, 0.0, 100.0, 0.005, integral,
                                              derivative, -0.01, -0.01, 1.0, 0.5, False)
    assert integral == -0.5


def test_gain_sets_and_names():
    assert resolve_controller("pid").gains is GAIN_SETS[DEFAULT_GAINS]
    assert resolve_controller("paper_table1").gains is PAPER_TABLE1
    assert resolve_controller("none").kind == "none"
    assert resolve_controller(TUNED).gains is TUNED
    with pytest.raises(InvalidProblem, match="unknown controller"):
        resolve_controller("lqr")
    with pytest.raises(InvalidProblem, match="outside the unit circle"):
        Controller("pid", PidGains("fast", (1, 1, 1), (1, 1, 1), (0, 0, 0), (500, 1, 1)), 0.005)
    with pytest.raises(InvalidProblem):
        PidGains("bad", (1, -1, 1), (1, 1, 1), (0, 0, 0), (1, 1, 1))


def test_table1_is_unstable_on_this_plant_and_the_tuned_gains_are_robust(machine):
    """The reason the default is not Table 1, and the tuning's result, on the linearised loops."""
    loops = tuning.loops(machine)
    table1 = [tuning.worst_margins(loops[j], PAPER_TABLE1.kp[j], PAPER_TABLE1.ki[j],
                                   PAPER_TABLE1.kd[j], PAPER_TABLE1.n[j]) for j in range(3)]
    assert not table1[0].stable and not table1[1].stable
    assert table1[2].ms > 10
    kp_grid = np.round(np.geomspace(0.1, 20.0, 24), 3)
    ki_grid = np.round(np.geomspace(0.01, 200.0, 44), 3)
    for j in range(3):
        tuned = tuning.worst_margins(loops[j], TUNED.kp[j], TUNED.ki[j], TUNED.kd[j], TUNED.n[j])
        assert tuned.stable and tuned.ms <= tuning.MAX_SENSITIVITY
        # MIGO: the next larger integral gain on the search grid fails for every kp
        assert TUNED.kp[j] in kp_grid and TUNED.ki[j] in ki_grid
        larger = ki_grid[np.searchsorted(ki_grid, TUNED.ki[j]) + 1]
        assert not any(tuning._acceptable(tuning.worst_margins(loops[j], kp, larger,
                                                               TUNED.kd[j], TUNED.n[j]))
                       for kp in kp_grid)
