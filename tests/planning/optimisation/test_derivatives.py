"""Hand-written rod-row derivatives against CasADi's automatic differentiation of the same NLP."""

import casadi as ca
import numpy as np
import pytest

from planning.optimisation.joint_problem import JointFormulation
from planning.optimisation.nlp import derivative_functions
from planning.optimisation.path_problem import PathFormulation
from planning.planners.problem import BoundaryState, RodLimits
from tests.planning.optimisation.helpers import THREE


def curved(s):
    return ca.vertcat(0.1 + 0.3 * s + 0.1 * ca.sin(3 * s), -1.6 + 0.5 * s**2, -1.0 + 0.6 * s)


def check_against_ad(spec, x, p, rng):
    g, jac_g, hess_lag = derivative_functions(spec)
    lam_f = ca.SX.sym("lam_f")
    lam_g = ca.SX.sym("lam_g", g.shape[0])
    reference_jacobian = ca.Function("j", [spec.x, spec.p], [ca.jacobian(g, spec.x)])
    if spec.residuals is None:
        lagrangian = lam_f * spec.f + ca.dot(lam_g, g)
        reference = ca.triu(ca.hessian(lagrangian, spec.x)[0])
    else:
        # Gauss-Newton objective: f is weight * |r|^2 plus terms linear in x, and its Hessian
        # is taken as 2 weight J'J; the constraints' Hessian stays exact.
        rest = spec.f - spec.residual_weight * ca.sumsqr(spec.residuals)
        linear = ca.Function("rest", [spec.x, spec.p], [ca.hessian(rest, spec.x)[0]])
        assert np.abs(np.array(linear(x, p))).max() <= 1e-12
        r_jacobian = ca.jacobian(spec.residuals, spec.x)
        reference = ca.triu(2 * lam_f * spec.residual_weight * ca.mtimes(r_jacobian.T, r_jacobian)
                            + ca.hessian(ca.dot(lam_g, g), spec.x)[0])
    reference_hessian = ca.Function("h", [spec.x, spec.p, lam_f, lam_g], [reference])
    lf, lg = rng.uniform(0.5, 2.0), rng.normal(size=g.shape[0])
    values, jacobian = jac_g(x, p)
    assert np.allclose(np.array(values).ravel(),
                       np.array(ca.Function("g", [spec.x, spec.p], [g])(x, p)).ravel())
    expected_j = np.array(reference_jacobian(x, p))
    found_j = np.array(jacobian)
    assert np.abs(found_j - expected_j).max() <= 1e-10 * (np.abs(expected_j).max() + 1)
    expected_h = np.array(reference_hessian(x, p, lf, lg))
    found_h = np.array(hess_lag(x, p, lf, lg))
    assert np.abs(found_h - expected_h).max() <= 1e-9 * (np.abs(expected_h).max() + 1)


@pytest.mark.parametrize("pump", [None, 2e-3], ids=["rods", "rods-and-pump"])
def test_joint_rows(machine, pump):
    rng = np.random.default_rng(1)
    limits = RodLimits.of(machine, max_pump_flow=pump)
    formulation = JointFormulation(machine, THREE, BoundaryState(), limits, 3)
    spec = formulation.spec()
    x, _ = formulation.guess(2.0)
    x = x + rng.normal(scale=0.05, size=x.size)
    check_against_ad(spec, x, formulation.parameters(3.0, 7.0), rng)


@pytest.mark.parametrize("pump", [None, 2e-3], ids=["rods", "rods-and-pump"])
def test_path_rows(machine, pump):
    rng = np.random.default_rng(2)
    limits = RodLimits.of(machine, max_pump_flow=pump)
    formulation = PathFormulation(machine, curved, np.zeros(0), limits, 5)
    spec = formulation.spec()
    x, _ = formulation.guess(1.5)
    x = x + rng.normal(scale=0.05, size=x.size)
    check_against_ad(spec, x, formulation.parameters(3.0, 7.0), rng)


@pytest.mark.parametrize("kind", ["line", "parabola"])
def test_cartesian_path_rows_and_the_written_out_jerk_derivatives(machine, kind, monkeypatch):
    """A Cartesian path takes the Gauss-Newton branch: its hand-written residual Jacobian (from
    the d4q/ds4 stack) and objective gradient against CasADi's AD of the same expressions (the
    stacks interpreted, which AD can go through: ``test_compiled`` holds the compiled ones to
    the same numbers)."""
    from planning.optimisation import path_problem
    from planning.optimisation.stacks import path_stacks

    monkeypatch.setattr(path_problem, "compiled_path_stacks", path_stacks)
    from planning.paths.tip_paths import LinePath, ParabolaPath
    from planning.planners.min_jerk import _path_family, _path_parameters
    from planning.planners.problem import PlanProblem
    from planning.optimisation.nlp import gradient_function

    rng = np.random.default_rng(3)
    limits = RodLimits.of(machine)
    tip = (LinePath((3.5, -1.1), (1.0, -1.1), (-2.4435, -2.4435)) if kind == "line"
           else ParabolaPath((3.6, -1.1), (1.6, -1.1), 0.5, (-1.92, -3.14)))
    _, parameters = _path_parameters(PlanProblem(machine, None, limits), tip)
    formulation = PathFormulation(machine, _path_family(machine, kind), parameters, limits, 5)
    spec = formulation.spec()
    assert spec.residuals is not None  # the Gauss-Newton branch
    x, _ = formulation.guess(1.5)
    x = x + rng.normal(scale=0.02, size=x.size)
    p = formulation.parameters(3.0, 7.0)
    check_against_ad(spec, x, p, rng)
    f, gradient = gradient_function(spec)(x, p)
    expected = ca.Function("g", [spec.x, spec.p], [spec.f, ca.gradient(spec.f, spec.x)])(x, p)
    assert float(f) == pytest.approx(float(expected[0]), rel=1e-12)
    reference = np.array(expected[1]).ravel()
    assert np.abs(np.array(gradient).ravel() - reference).max() <= 1e-10 * (
        np.abs(reference).max() + 1)
