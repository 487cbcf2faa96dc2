"""Assemble an NLP whose rod rows carry hand-written derivatives into an Ipopt solver.

An ``NlpSpec`` splits the constraints in two: ``g_smooth`` (dynamics, duration; polynomial, cheap
for CasADi's automatic differentiation) and the rod rows of a ``RodLayout`` (``rod_rows.py``;
derivatives from the linkage's derivative stack). The solver gets the Jacobian and the Hessian of
the Lagrangian as explicit functions, so Ipopt's exact-Hessian iterations stay cheap.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from planning.optimisation.rod_rows import RodLayout, rod_rows

IPOPT_OPTIONS = {
    "print_level": 0,
    "sb": "yes",
    "max_iter": 500,
    # The initial guess (a quintic) is close: a small initial barrier parameter saves iterations.
    # Measured over rest-to-rest, free-time, shortest-time and 2 to 5 waypoint cases: 6-22
    # iterations against 7-41 with Ipopt's default 0.1 (mu_strategy adaptive: 5-57).
    "mu_init": 1e-3,
    # Ipopt's default acceptable point may violate constraints by 1e-2: far too loose for
    # waypoints and the dynamics; the dense re-check would catch it, but better not to return it.
    "acceptable_constr_viol_tol": 1e-7,
    # (Measured and not kept: Ipopt's fast_step_computation and MUMPS without its scaling each
    # took 5-10 % off Ipopt's time on the presets in the same iterations, but with the first a
    # three-waypoint plan under a pump-flow limit no longer converged, and with the second a
    # 1e-6 rad move stopped at 1.6 ms, not the 8.4 ms its jerk asks for.)
}

WARM_START_OPTIONS = {
    # From a solution's primal and dual point (the same problem again, or the next pass of the
    # frozen dynamic rows): kept nearly where it is, at a barrier parameter near the end of a
    # solve. A two-waypoint plan's second solve took 16 iterations from its own solution
    # without its multipliers, 3 with them.
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-9,
    "warm_start_mult_bound_push": 1e-9,
    "mu_init": 1e-6,
    # From a solution of a nearby problem, the optimality tolerance (of the NLP scaled so that
    # its objective is near 1) 1e-6 instead of Ipopt's 1e-8: the presets' last pass 12-13 -> 9
    # iterations, their jerk within 1e-5 of the 1e-8 solution, far inside the 0.5 % accuracy
    # (``test_min_jerk_accuracy.py``). Not from a guess: a 1e-6 rad move's free-time solve then
    # stopped on its flat objective at 1.6 ms, not the 8.4 ms its jerk asks for.
    "tol": 1e-6,
}

PASS_OPTIONS = {
    # A solve whose solution only gives the points at which the next solve takes its frozen
    # rows (``frozen_rows``: the first pass of a planned load's dynamic limits, from the guess;
    # the rows are taken again at its solution and solved at the full tolerance from there):
    # its last digits are thrown away. The presets as /plan plans them: min_jerk 20 + 12 -> 10
    # + 9 iterations (digging; with ``WARM_START_OPTIONS``' tolerance), 23 + 13 -> 12 + 9
    # (levelling); jerk_limited 17 + 10 -> 17 in all, 23 + 13 -> 23; the same plans to 1e-5 of
    # their jerk, 1e-6 of their duration. (Ipopt's absolute criteria, at 1e-4, stopped the
    # first pass 2-4 iterations later at any tol from 1e-4 to 1e-2; at 1e-2 as at 1e-3. Capped
    # at 5 or 8 iterations, the next pass took longer on some presets.)
    "tol": 1e-3,
    "constr_viol_tol": 1e-3,
    "compl_inf_tol": 1e-3,
}

CALLBACK_STEP = 1
"""Iterations between deadline checks (compiled, ``solver.CompiledDeadline``, a check costs
next to nothing; the Python one, without a compiler, 60-150 us)."""


@dataclass(frozen=True)
class NlpSpec:
    """Decision vector ``x``, parameters ``p``, objective ``f``, smooth rows ``g_smooth`` and the
    rod rows of ``rods`` (appended after ``g_smooth``)."""

    x: ca.SX
    p: ca.SX
    f: ca.SX
    g_smooth: ca.SX
    rods: RodLayout
    residuals: ca.SX | None = None
    """When given, ``f`` is ``residual_weight * sumsqr(residuals)`` plus terms linear in ``x``,
    and the objective's Hessian is the Gauss-Newton one, ``2 residual_weight J' J``: see
    ``derivative_functions``."""
    residual_weight: ca.SX | float = 1.0
    residual_jacobian: ca.SX | None = None
    """d residuals / dx when written out by the formulation (else CasADi's AD of
    ``residuals``)."""
    linear_objective: ca.SX | None = None
    """When given with ``residual_jacobian``: the terms of ``f`` linear in ``x`` (so that f =
    residual_weight * sumsqr(residuals) + linear_objective), and the objective's gradient is
    2 residual_weight J' r + its gradient, not CasADi's reverse sweep through the residuals."""

    @property
    def smooth_rows(self) -> int:
        return self.g_smooth.shape[0]

    @property
    def rows(self) -> int:
        """All constraint rows."""
        return self.smooth_rows + self.rods.rows


def gradient_function(spec: NlpSpec) -> ca.Function | None:
    """``nlp_grad_f``: (x, p) -> (f, df/dx) from the residuals' Jacobian, or None when the spec
    has no hand-written one (``nlpsol`` then differentiates ``f`` itself)."""
    if spec.residual_jacobian is None or spec.linear_objective is None:
        return None
    gradient = (2.0 * spec.residual_weight * ca.mtimes(spec.residual_jacobian.T, spec.residuals)
                + ca.gradient(spec.linear_objective, spec.x))
    return ca.Function("nlp_grad_f", [spec.x, spec.p], [spec.f, gradient], ["x", "p"],
                       ["f", "grad_f_x"])


def derivative_functions(spec: NlpSpec) -> tuple[ca.SX, ca.Function, ca.Function]:
    """(all rows g, ``nlp_jac_g``: (x, p) -> (g, dg/dx), ``nlp_hess_l``: (x, p, lam_f, lam_g) ->
    upper triangle of the Hessian of lam_f f + lam_g' g), in the form ``nlpsol`` takes."""
    x, p = spec.x, spec.p
    lam_f = ca.SX.sym("lam_f")
    lam_g = ca.SX.sym("lam_g", spec.rows)
    rods = rod_rows(spec.rods, x, lam_g[spec.smooth_rows:])
    g = ca.vertcat(spec.g_smooth, rods.g)
    jacobian = ca.vertcat(ca.jacobian(spec.g_smooth, x), rods.jacobian)
    if spec.residuals is None:
        lagrangian = lam_f * spec.f + ca.dot(lam_g[:spec.smooth_rows], spec.g_smooth)
        hessian = ca.triu(ca.hessian(lagrangian, x)[0]) + rods.hessian
    else:
        # Gauss-Newton for the objective: the exact Hessian of a jerk integral along a path
        # needs the path's fifth derivative through the inverse kinematics (~85 % of the
        # Hessian's instructions); J' J needs only the fourth, as the gradient does. Ipopt
        # still converges to the exact optimum (the gradient is exact), in about as many
        # iterations on the presets.
        residual_jacobian = (spec.residual_jacobian if spec.residual_jacobian is not None
                             else ca.jacobian(spec.residuals, x))
        constraints = ca.dot(lam_g[:spec.smooth_rows], spec.g_smooth)
        hessian = (ca.triu(2.0 * lam_f * spec.residual_weight
                           * ca.mtimes(residual_jacobian.T, residual_jacobian))
                   + ca.triu(ca.hessian(constraints, x)[0]) + rods.hessian)
    jac_g = ca.Function("nlp_jac_g", [x, p], [g, jacobian], ["x", "p"], ["g", "jac_g_x"])
    hess_lag = ca.Function("nlp_hess_l", [x, p, lam_f, lam_g], [hessian],
                           ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
    return g, jac_g, hess_lag


def ipopt_solvers(name: str, spec: NlpSpec, iteration_callback: ca.Function | None = None,
                  variants: tuple = ({}, WARM_START_OPTIONS)) -> list[ca.Function]:
    """One ``nlpsol`` Ipopt function for ``spec`` per dict of Ipopt options in ``variants`` (over
    ``IPOPT_OPTIONS``), sharing one set of derivative functions (the costly part of a build):
    by default a cold one and one that starts from a given primal-dual point."""
    g, jac_g, hess_lag = derivative_functions(spec)
    grad_f = gradient_function(spec)
    functions = []
    for variant in variants:
        options = {"ipopt": {**IPOPT_OPTIONS, **variant}, "print_time": False,
                   "jac_g": jac_g, "hess_lag": hess_lag, "calc_lam_p": False}
        if grad_f is not None:
            options["grad_f"] = grad_f
        if iteration_callback is not None:
            # every iteration, for a deadline (``solver.deadline_callback``)
            options["iteration_callback"] = iteration_callback
            options["iteration_callback_step"] = CALLBACK_STEP
        functions.append(ca.nlpsol(name, "ipopt", {"x": spec.x, "p": spec.p, "f": spec.f,
                                                   "g": g}, options))
    return functions
