"""The paper's linkage chain (signed) against independent vector geometry, and its derivatives."""

import math

import numpy as np
import pytest

from planning.kinematics import linkage
from planning.kinematics.jet import Jet
from planning.kinematics.cylinders import (casadi_cylinder_lengths, cylinder_derivatives,
                                           cylinder_lengths, joint_angles, rod_displacements)
from planning.errors import Unreachable
from tests import oracles


def random_joints(machine, n, seed=0):
    rng = np.random.default_rng(seed)
    low, high = machine.joint_limits[:, 0], machine.joint_limits[:, 1]
    return rng.uniform(low, high, size=(n, 3))


def test_chain_matches_vector_geometry_over_the_whole_range(machine):
    q = random_joints(machine, 20_000)
    theta_b = machine.linkage_constants.theta_b
    assert (q[:, 2] < theta_b).sum() > 1000 and (q[:, 2] >= theta_b).sum() > 1000
    error = np.abs(cylinder_lengths(machine, q) - oracles.cylinder_lengths(machine, q))
    assert error.max() < 1e-9, error.max(axis=0)


def test_chain_matches_vector_geometry_at_the_range_ends_and_branch_points(machine):
    k = machine.linkage_constants
    near = np.array([k.theta_b, k.theta_b - 1e-9, k.theta_b + 1e-9, math.radians(-103.0)])
    bucket = np.concatenate([machine.joint_limits[2], near, near + 1e-7])
    q = np.column_stack([np.zeros_like(bucket), np.full_like(bucket, -1.5), bucket])
    error = np.abs(cylinder_lengths(machine, q) - oracles.cylinder_lengths(machine, q))
    assert error.max() < 1e-12


def test_theta_b_is_where_c4_crosses_the_line_c3_o3_inside_the_bucket_range(machine):
    k = machine.linkage_constants
    low, high = machine.joint_limits[2]
    assert low < k.theta_b < high
    assert math.degrees(k.theta_b) == pytest.approx(-111.1, abs=0.05)
    pins = oracles.world_pins(machine, np.array([[0.0, -1.0, k.theta_b]]))
    c3, o3, c4 = pins["C3"][0], pins["O3"][0], pins["C4"][0]
    assert abs(oracles.cross(o3 - c3, c4 - c3)) < 1e-12       # collinear
    assert np.dot(o3 - c3, c4 - o3) > 0                        # C4 beyond O3

    # The paper's branch is the side of the line C3 O3 that C4 is on: below theta_b it is one side,
    # above it the other. The signed angle (6) flips sign there.
    for offset, side in ((-0.01, -1), (0.01, 1)):
        p = oracles.world_pins(machine, np.array([[0.0, -1.0, k.theta_b + offset]]))
        turn = oracles.cross(p["O3"][0] - p["C3"][0], p["C4"][0] - p["C3"][0])
        assert np.sign(turn) == side


def _printed_bucket_length(k, theta4):
    """(5)-(17) exactly as printed: unsigned arccos angles, branch at theta_b, (16) as 2 pi - sum."""
    def law(a, b, angle):
        return np.sqrt(a * a + b * b - 2 * a * b * np.cos(angle))

    def angle(a, b, opposite):
        return np.arccos(np.clip((a * a + b * b - opposite * opposite) / (2 * a * b), -1, 1))

    below = theta4 < k.theta_b
    c3o3c4 = np.where(below, np.pi + theta4 + k.phi6 + k.phi7, np.pi - theta4 - k.phi6 - k.phi7)
    c3c4 = law(k.O3C3, k.O3C4, c3o3c4)
    o3c3c4 = angle(k.O3C3, c3c4, k.O3C4)
    c2c3c4 = angle(c3c4, k.C2C3, k.C2C4)
    c2c3o3 = np.where(below, c2c3c4 - o3c3c4, c2c3c4 + o3c3c4)
    c2o3 = law(k.O3C3, k.C2C3, c2c3o3)
    c2c4o3 = angle(k.C2C4, k.O3C4, c2o3)
    o2c4 = law(k.O2O3, k.O3C4, theta4 + k.phi6 - k.dir_O3O2)
    c1c4 = law(k.O3C1, k.O3C4, theta4 + k.phi6 - (np.pi - k.phi5))
    o2c4o3 = angle(o2c4, k.O3C4, k.O2O3)
    c1c4o2 = angle(c1c4, o2c4, k.C1O2)
    return law(c1c4, k.C2C4, 2 * np.pi - c1c4o2 - c2c4o3 - o2c4o3)


def test_printed_equation_16_fails_on_these_pins_and_the_signed_sum_holds(machine):
    """The brief's finding, kept as a check: (9)/(11) switch correctly, (16) as printed does not."""
    k = machine.linkage_constants
    theta4 = np.linspace(*machine.joint_limits[2], 2001)
    q = np.column_stack([np.zeros_like(theta4), np.full_like(theta4, -1.5), theta4])
    truth = oracles.cylinder_lengths(machine, q)[:, 2]
    printed_error = np.abs(_printed_bucket_length(k, theta4) - truth)
    assert printed_error.min() > 1e-3          # wrong everywhere in the range, by over 1 mm
    assert np.abs(linkage.bucket_cylinder_length(k, theta4) - truth).max() < 1e-12


def test_reference_pose_of_the_data_sheet(machine):
    pose = machine.reference_pose
    q = np.radians([pose["joints_deg"]])
    lengths = cylinder_lengths(machine, q)[0]
    assert lengths == pytest.approx(pose["cylinder_lengths_m"], abs=5e-4)   # sheet rounds to mm
    pins = oracles.world_pins(machine, q)
    assert pins["O2"][0] == pytest.approx(pose["O2"], abs=1e-12)
    assert pins["O3"][0] == pytest.approx(pose["O3"], abs=1e-12)
    assert pins["tip"][0] == pytest.approx(pose["tip"], abs=5e-4)


def test_rod_displacement_is_length_minus_retracted_length(machine):
    lengths = cylinder_lengths(machine, machine.joint_limits.T)
    displacement = rod_displacements(machine, lengths)
    assert displacement.min() >= -1e-12
    assert displacement.max(axis=0) == pytest.approx([c.stroke for c in machine.cylinders], abs=1e-9)


def test_first_and_second_derivatives_match_finite_differences(machine):
    q = random_joints(machine, 5000, seed=1)
    _, first, second = cylinder_derivatives(machine, q)
    h1, h2 = 1e-6, 1e-4
    fd1 = (cylinder_lengths(machine, q + h1) - cylinder_lengths(machine, q - h1)) / (2 * h1)
    fd2 = (cylinder_lengths(machine, q + h2) - 2 * cylinder_lengths(machine, q)
           + cylinder_lengths(machine, q - h2)) / h2**2
    assert np.abs(first - fd1).max() < 1e-8
    assert np.abs(second - fd2).max() < 1e-5


def test_forward_mode_derivatives_equal_casadi_automatic_differentiation(machine):
    import casadi as ca

    theta = ca.SX.sym("theta", 3)
    lengths = casadi_cylinder_lengths(machine, theta)
    first = ca.diag(ca.jacobian(lengths, theta))
    second = ca.diag(ca.jacobian(first, theta))
    f = ca.Function("f", [theta], [lengths, first, second])
    q = random_joints(machine, 3000, seed=2)
    expected = [np.asarray(v).T for v in f(q.T)]
    for ours, theirs in zip(cylinder_derivatives(machine, q), expected):
        assert np.abs(ours - theirs).max() < 1e-12


def test_fourth_order_jets_equal_casadi_automatic_differentiation(machine):
    """The linkage and the tip inverse kinematics on fourth-order jets (the rod snap of the
    jerk peak search) against CasADi's symbolic derivatives of the same equations."""
    import casadi as ca

    from planning.kinematics.jet import Jet
    from planning.kinematics.tip import inverse_kinematics

    theta = ca.SX.sym("theta", 3)
    derivatives = [casadi_cylinder_lengths(machine, theta)]
    for _ in range(4):
        derivatives.append(ca.diag(ca.jacobian(derivatives[-1], theta)))
    q = random_joints(machine, 2000, seed=5)
    expected = [np.asarray(v).T for v in ca.Function("f", [theta], derivatives)(q.T)]
    k = machine.linkage_constants
    jets = [f(k, Jet.variable(q[:, j], order=4)) for j, f in enumerate(linkage.LENGTH_FUNCTIONS)]
    for part, theirs in zip(("v", "d1", "d2", "d3", "d4"), expected):
        ours = np.stack([getattr(jet, part) for jet in jets], axis=-1)
        assert np.abs(ours - theirs).max() < 1e-12 * max(1.0, np.abs(theirs).max()), part

    # a curved tip path through the inverse kinematics (sqrt, arccos, atan2, division)
    s = ca.SX.sym("s")

    def pose(u):
        return 3.0 + 0.5 * u + 0.3 * u * u, -1.1 - 0.4 * u + 0.2 * u * u * u, \
            -2.4 + 0.7 * u - 0.1 * u * u * u * u

    angles = [ca.vertcat(*inverse_kinematics(machine, *pose(s)))]
    for _ in range(4):
        angles.append(ca.jacobian(angles[-1], s))
    at = np.linspace(0.0, 1.0, 41)
    expected = np.asarray(ca.Function("g", [s], angles).map(at.size)(at[None, :]))
    jets = inverse_kinematics(machine, *pose(Jet.variable(at, order=4)))
    for i, part in enumerate(("v", "d1", "d2", "d3", "d4")):
        ours = np.stack([np.broadcast_to(getattr(jet, part), at.shape) for jet in jets])
        theirs = np.asarray(expected[i])
        assert np.abs(ours - theirs).max() < 1e-12 * max(1.0, np.abs(theirs).max()), part


def test_inverse_of_forward_is_identity(machine):
    q = random_joints(machine, 10_000, seed=3)
    q = np.vstack([q, machine.joint_limits.T])
    recovered = joint_angles(machine, cylinder_lengths(machine, q))
    assert np.abs(recovered - q).max() < 1e-9


def test_inverse_refuses_a_length_outside_the_stroke(machine):
    lengths = cylinder_lengths(machine, random_joints(machine, 3, seed=4))
    lengths[2, 1] = machine.cylinders[1].max_length + 0.01
    with pytest.raises(Unreachable) as info:
        joint_angles(machine, lengths)
    assert info.value.field == "cylinders.stick.2"
    assert "stroke" in info.value.message


def test_packed_jets_equal_casadi_to_third_order_and_unpacked_jets_to_the_bit(machine):
    """A jet of a 1-D array runs packed and compiled (``jet_kernels.py``), any other on numpy
    parts: both give CasADi's derivatives to third order, and the same numbers to the bit."""
    import casadi as ca

    theta = ca.SX.sym("theta", 3)
    lengths = casadi_cylinder_lengths(machine, theta)
    derivatives = [lengths]
    for _ in range(3):
        derivatives.append(ca.diag(ca.jacobian(derivatives[-1], theta)))
    f = ca.Function("f", [theta], derivatives)
    q = random_joints(machine, 3000, seed=7)
    expected = [np.asarray(v).T for v in f(q.T)]
    k = machine.linkage_constants
    for j, length in enumerate(linkage.LENGTH_FUNCTIONS):
        packed = length(k, Jet.variable(q[:, j]))
        ones, zeros = np.ones(len(q)), np.zeros(len(q))
        unpacked = length(k, Jet(q[:, j][:, None], ones[:, None], zeros[:, None],
                                 zeros[:, None]))
        assert packed._packed is not None and unpacked._packed is None
        for order, part in enumerate(("v", "d1", "d2", "d3")):
            ours = getattr(packed, part)
            scale = np.abs(expected[order][:, j]).max()
            assert np.abs(ours - expected[order][:, j]).max() < 1e-10 * scale, (j, part)
            np.testing.assert_array_equal(ours, getattr(unpacked, part)[:, 0])
