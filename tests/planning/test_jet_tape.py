"""The linkage's and the inverse kinematics' jets replayed compiled (``jet_tape.py``) against
CasADi's automatic differentiation of the same equations, and against the jets themselves (the
same numbers to the bit: the answers recorded before the tape are compared bit for bit,
``tests/service/test_recorded_answers.py``)."""

import numpy as np
import pytest

from planning.kinematics import linkage
from planning.kinematics.cylinders import casadi_cylinder_lengths, length_jets
from planning.kinematics.jet import Jet
from planning.kinematics.jet_tape import trace, variables
from planning.kinematics.tip import inverse_kinematics
from planning.paths.joint_paths import TipFollowingPath
from planning.paths.tip_paths import ParabolaPath, SplinePath


def _casadi_derivatives(expression, symbol, points, order=3):
    """(order + 1) arrays (N, 3): ``expression`` (3,) of the 3 ``symbol``s and its derivatives
    along each one's own axis (diagonal), at ``points`` (N, 3)."""
    import casadi as ca

    derivatives = [expression]
    for _ in range(order):
        derivatives.append(ca.diag(ca.jacobian(derivatives[-1], symbol)))
    f = ca.Function("f", [symbol], derivatives)
    return [np.asarray(v).T for v in f(points.T)]


@pytest.mark.parametrize("order", [2, 3])
def test_length_jets_equal_casadi_to_third_order(machine, order):
    import casadi as ca

    rng = np.random.default_rng(3)
    q = rng.uniform(machine.joint_limits[:, 0], machine.joint_limits[:, 1], size=(4000, 3))
    theta = ca.SX.sym("theta", 3)
    expected = _casadi_derivatives(casadi_cylinder_lengths(machine, theta), theta, q, order)
    found = length_jets(machine, q, order)
    assert found.shape == (3, order + 1, len(q))
    for k in range(order + 1):
        scale = np.abs(expected[k]).max(axis=0)
        assert np.all(np.abs(found[:, k].T - expected[k]).max(axis=0) < 1e-10 * scale), k


@pytest.mark.parametrize("points", [1, 2, 7, 64, 65, 401, 3000])
@pytest.mark.parametrize("order", [2, 3])
def test_length_jets_equal_the_python_jets_to_the_bit(machine, points, order):
    rng = np.random.default_rng(points)
    q = rng.uniform(machine.joint_limits[:, 0], machine.joint_limits[:, 1], size=(points, 3))
    found = length_jets(machine, q, order)
    for j, length in enumerate(linkage.LENGTH_FUNCTIONS):
        jet = length(machine.linkage_constants, Jet.variable(q[:, j], order))
        for k, part in enumerate(("v", "d1", "d2", "d3")[:order + 1]):
            np.testing.assert_array_equal(found[j, k], getattr(jet, part), err_msg=(j, part))


def test_tip_path_derivatives_equal_casadi_of_the_inverse_kinematics(machine):
    """A digging parabola: q(s) and its first three derivatives along s from the compiled tape
    against CasADi's AD of the inverse kinematics of the parabola written as a CasADi
    expression; a tip spline (its pose a scipy spline, not CasADi's) against the Python jets,
    to the bit."""
    import casadi as ca

    parabola = ParabolaPath((3.6, -1.1), (1.6, -1.1), 0.5, (-1.92, -3.14))   # paper-digging
    path = TipFollowingPath(machine, parabola)
    s = np.linspace(0.0, 1.0, 801)
    found = path.derivatives(s)
    symbol = ca.SX.sym("s")
    q = ca.vertcat(*inverse_kinematics(machine, *parabola.pose(symbol)))
    derivatives = [q]
    for _ in range(3):
        derivatives.append(ca.jacobian(derivatives[-1], symbol))
    f = ca.Function("f", [symbol], derivatives)
    expected = [np.asarray(v).T for v in f(s[None, :])]
    expected[0] = expected[0] - path._turns
    for k in range(4):
        scale = np.abs(expected[k]).max()
        assert np.abs(found[k] - expected[k]).max() < 1e-10 * scale, k

    waypoints = np.array([[3.6, -1.1, -1.92], [3.0, -1.3, -2.3], [2.3, -1.4, -2.8],
                          [1.6, -1.1, -3.1]])
    spline = SplinePath(waypoints, machine.segment_lengths[2])
    path = TipFollowingPath(machine, spline)
    found = path.derivatives(s)
    jets = inverse_kinematics(machine, *spline.pose(Jet.variable(s)))
    for k, part in enumerate(("v", "d1", "d2", "d3")):
        theirs = np.stack([getattr(jet, part) for jet in jets], axis=-1)
        if k == 0:
            theirs = theirs - path._turns
        np.testing.assert_array_equal(found[k], theirs, err_msg=part)


def test_second_order_inputs_give_second_order_outputs_and_constants_fold():
    tape = trace(lambda x, y: (x * y + 2.0, 3.0), 2)
    x = np.array([[1.0, 2.0], [1.0, 1.0], [0.0, 0.0]])
    y = np.array([[3.0, 4.0], [0.0, 2.0], [0.0, 1.0]])
    found = tape(np.stack([x, y]))
    # (x y)' = x' y + x y', (x y)'' = x'' y + 2 x' y' + x y''
    np.testing.assert_array_equal(found[0], [[5.0, 10.0], [3.0, 8.0], [0.0, 6.0]])
    np.testing.assert_array_equal(found[1], [[3.0, 3.0], [0.0, 0.0], [0.0, 0.0]])
    assert tape(variables(np.array([[0.5, 1.5]]).T.repeat(2, axis=1))).shape == (2, 4, 2)


def test_a_function_that_branches_on_a_value_or_meets_an_array_is_refused():
    with pytest.raises(TypeError, match="truth value"):
        trace(lambda x: x if x > 0.0 else -x, 1)
    with pytest.raises(TypeError):
        trace(lambda x: x * np.ones(3), 1)
