"""Load-aware TOPP-RA against an independent phase-plane optimum under the same limits.

The oracle builds every limit itself along the path, as the README and ``planning/constraints``
state them: inverse dynamics from Pinocchio's RNEA on ``models/boreks2201.urdf`` (payload added
as Pinocchio's point inertia), the tooth's Jacobian from Pinocchio, the soil by the simulator's
scalar law, the open valve by the simulator's valve function, seal friction bounded by the
documented tangent, the outlet chamber's relief by the steady chamber balance of the module
docstring of ``planning/constraints/outlet_pressure.py`` solved here as a linear system, with
the tangent it documents. It then integrates the phase plane (u, x) = (s'', s'^2) on a grid 20 times
finer than TOPP-RA's: the largest x each point allows, a forward pass at the largest u and a
backward pass at the smallest, and the time 2 ds / (sqrt(x_k) + sqrt(x_k+1)).
"""

import dataclasses
import functools

import numpy as np
import pinocchio as pin
import pytest

from planning.constraints import FORCE_MARGIN, VALVE_MARGIN
from planning.constraints.cylinder_force import TANGENT_FRACTION
from planning.dynamics.load import Load
from planning.kinematics.cylinders import cylinder_derivatives
from planning.paths.joint_paths import TipFollowingPath
from planning.paths.tip_paths import LinePath, ParabolaPath
from planning.planners import plan
from planning.planners.problem import CartesianPath, PlanProblem, RodLimits
from planning.simulation.hydraulics import (HydraulicParameters, inlet_speed_squared,
                                            machine_cylinders, open_valve_speed_squared)
from planning.simulation.soil import SOILS, tooth_force
from planning.simulation.urdf import urdf_path
from tests.planning.dynamics.outlet_oracle import outlet_rows, outlet_speed
from tests.planning.optimisation.test_load_rows import oracle_forces, oracle_ratios, rod_levers

POINTS = 2001


def _model(machine, payload):
    model = pin.buildModelFromUrdf(str(urdf_path(machine)))
    model.gravity = pin.Motion(np.array([0.0, -9.81, 0.0]), np.zeros(3))
    com = machine.bodies[2].com
    bucket = model.getJointId("bucket")
    model.inertias[bucket] = model.inertias[bucket] + pin.Inertia(
        payload, np.array([com[0], com[1], 0.0]), np.zeros((3, 3)))
    return model


def _rows(machine, tip_path, payload, soil, tangent_at_speed_limit=False):
    """a u + b x <= bound at POINTS points, (M, R) each; the outlet rows' tangent at the load
    where the outlet speed is the fastest each rod can move at each point, or, with
    ``tangent_at_speed_limit``, its speed limit (as the optimisers' frozen rows take it)."""
    s = np.linspace(0.0, 1.0, POINTS)
    q, qs, qss, _ = TipFollowingPath(machine, tip_path).derivatives(s, order=2)
    _, lever, second = cylinder_derivatives(machine, q)
    c1, c2 = lever * qs, second * qs**2 + lever * qss
    model = _model(machine, payload)
    data = model.createData()
    frame = model.getFrameId("tip")
    zero = np.zeros(3)
    inertia, quadratic, static, soil_force = (np.zeros_like(q) for _ in range(4))
    for k in range(POINTS):
        g = pin.rnea(model, data, q[k], zero, zero)
        inertia[k] = (pin.rnea(model, data, q[k], zero, qs[k]) - g) / lever[k]
        quadratic[k] = (pin.rnea(model, data, q[k], qs[k], qss[k]) - g) / lever[k]
        static[k] = g / lever[k]
        if soil is not None:
            jacobian = pin.computeFrameJacobian(model, data, q[k], frame,
                                                pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:2]
            tip = data.oMf[frame].translation
            v = jacobian @ qs[k] * 1e9          # the full resistance: far above smoothing speed
            f = np.array(tooth_force(soil.specific_cutting_resistance_pa
                                     * machine.extras["bucket_width_m"], soil.normal_ratio,
                                     -machine.o1_height, tip[1], v[0], v[1]))
            soil_force[k] = -(jacobian.T @ f) / lever[k]
    params = HydraulicParameters.from_machine(machine)
    cylinders = machine_cylinders(machine)
    limits = RodLimits.of(machine)
    # the fastest each rod can move at each point: its share of the path speed the rod speed
    # limits allow there (the outlet row's tangent point)
    speed_limits = np.where(c1 >= 0, limits.max_extend_speed, limits.max_retract_speed)
    with np.errstate(divide="ignore"):
        path_speed = np.min(np.where(c1 != 0, speed_limits / np.abs(c1), np.inf), axis=1)
    reach = np.minimum(np.abs(c1) * np.where(np.isfinite(path_speed), path_speed, 0.0)[:, None],
                       speed_limits)
    rows = []
    for j, cyl in enumerate(cylinders):
        ext = c1[:, j] >= 0
        w = TANGENT_FRACTION * np.where(ext, limits.max_extend_speed[j],
                                        limits.max_retract_speed[j])
        moving_up, moving_down = c1[:, j] > 0, c1[:, j] < 0
        fric_b = cyl.viscous * c1[:, j]**2 / (2 * w)
        fric_c = cyl.coulomb + cyl.viscous * w / 2
        up = (inertia[:, j], quadratic[:, j] + moving_up * fric_b,
              static[:, j] + np.maximum(soil_force[:, j], 0) + moving_up * fric_c)
        down = (inertia[:, j], quadratic[:, j] - moving_down * fric_b,
                static[:, j] + np.minimum(soil_force[:, j], 0) - moving_down * fric_c)
        speed = np.where(ext, limits.max_extend_speed[j], limits.max_retract_speed[j])
        rows.append((0 * s, c1[:, j]**2, speed**2))                           # rod speed
        amax = limits.max_acceleration[j]
        rows += [(c1[:, j], c2[:, j], amax + 0 * s), (-c1[:, j], -c2[:, j], amax + 0 * s)]
        rows.append((up[0], up[1], FORCE_MARGIN * cyl.piston_area * params.relief_pressure_pa
                     - up[2]))
        rows.append((-down[0], -down[1], FORCE_MARGIN * cyl.annulus_area
                     * params.relief_pressure_pa + down[2]))
        # valve: c1^2 x <= m^2 (k + slope F), F the bound that tightens it
        k_ext = open_valve_speed_squared(cyl, params, 0.0, True)
        k_ret = open_valve_speed_squared(cyl, params, 0.0, False)
        sl_ext = open_valve_speed_squared(cyl, params, 1e5, True) - k_ext
        sl_ret = open_valve_speed_squared(cyl, params, 1e5, False) - k_ret
        k, slope = np.where(ext, k_ext, k_ret), np.where(ext, sl_ext, sl_ret) / 1e5
        fb, fc = np.where(ext, up[1], down[1]), np.where(ext, up[2], down[2])
        m2 = VALVE_MARGIN**2
        rows.append((-m2 * slope * inertia[:, j], c1[:, j]**2 - m2 * slope * fb,
                     m2 * (k + slope * fc)))
        inlet = np.where(ext, inlet_speed_squared(cyl, params, True),
                         inlet_speed_squared(cyl, params, False))
        rows.append((0 * s, c1[:, j]**2, m2 * inlet))
        # outlet chamber: the load against the motion, from the side that tightens
        for retracting, moving, load in ((True, moving_down, up),
                                         (False, moving_up, tuple(-v for v in down))):
            vmax = limits.max_retract_speed[j] if retracting else limits.max_extend_speed[j]
            for found in outlet_rows(cyl, params, vmax, retracting, load, moving,
                                     None if tangent_at_speed_limit else reach[:, j]):
                ra, rb, rest, weight = (np.array(v) for v in zip(*found))
                rows.append((np.where(moving, ra, 0.0),
                             np.where(moving, rb + weight * c1[:, j]**2, 0.0),
                             np.where(moving, rest, 1.0)))
    a, b, bound = (np.stack([r[i] for r in rows], axis=1) for i in range(3))
    return s, a, b, bound


def _u_range(a, b, bound, x):
    """(lowest, highest) s'' allowed at each point with s'^2 = x; +-inf where unbounded."""
    rest = bound - b * x[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        limit = rest / a
    high = np.min(np.where(a > 0, limit, np.inf), axis=1)
    low = np.max(np.where(a < 0, limit, -np.inf), axis=1)
    ok = np.all(np.where(a == 0, rest >= 0, True), axis=1) & (low <= high)
    return low, high, ok


def phase_plane_duration(s, a, b, bound) -> float:
    """Reachability in the phase plane: backwards, the largest x_k from which some allowed u
    reaches x_k+1 = x_k + 2 ds u within the set controllable from k+1 (bisection on x); then
    forwards from rest, the largest allowed u that stays in it."""
    ds = np.diff(s)
    control = np.zeros(s.size)          # the end is reached at rest
    for k in range(s.size - 2, -1, -1):
        rows = (a[k:k + 1], b[k:k + 1], bound[k:k + 1])

        def reaches(x):
            low, high, ok = _u_range(*rows, np.array([x]))
            return ok[0] and x + 2 * ds[k] * low[0] <= control[k + 1] and \
                x + 2 * ds[k] * high[0] >= 0.0

        assert reaches(0.0)
        lo, hi = 0.0, 100.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if reaches(mid) else (lo, mid)
        control[k] = lo
    x = np.zeros(s.size)
    for k in range(s.size - 1):
        low, high, _ = _u_range(a[k:k + 1], b[k:k + 1], bound[k:k + 1], x[k:k + 1])
        x[k + 1] = max(min(control[k + 1], x[k] + 2 * ds[k] * high[0]), 0.0)
        assert x[k + 1] >= x[k] + 2 * ds[k] * low[0] - 1e-9     # an allowed u got there
    return float(np.sum(2 * ds / (np.sqrt(x[:-1]) + np.sqrt(x[1:]))))


CASES = {
    "digging, 200 kg, soil I": (ParabolaPath((3.8, -1.1), (1.8, -1.1), 0.3,
                                             (-1.9198621771937625, -np.pi)), 200.0, "I"),
    "digging, 450 kg": (ParabolaPath((3.6, -1.1), (1.6, -1.1), 0.5,
                                     (-1.9198621771937625, -np.pi)), 450.0, None),
    "digging, 450 kg, soil I": (ParabolaPath((3.6, -1.1), (1.6, -1.1), 0.5,
                                             (-1.9198621771937625, -np.pi)), 450.0, "I"),
    "digging 0.3 m, 450 kg, soil I": (ParabolaPath((3.8, -1.1), (1.8, -1.1), 0.3,
                                                   (-1.9198621771937625, -np.pi)), 450.0, "I"),
    "digging 0.3 m, 450 kg, soil II": (ParabolaPath((3.8, -1.1), (1.8, -1.1), 0.3,
                                                    (-1.9198621771937625, -np.pi)), 450.0, "II"),
    "levelling, 0 kg": (LinePath((3.5, -1.1), (1.0, -1.1), (-2.4435, -2.4435)), 0.0, None),
}


@functools.lru_cache(maxsize=None)
def _optimum(machine, case: str, tangent_at_speed_limit: bool = False) -> float:
    """The phase-plane optimum (s) of one of ``CASES``, once per session (``_rows``)."""
    tip_path, payload, soil = CASES[case]
    return phase_plane_duration(*_rows(machine, tip_path, payload,
                                       SOILS[soil] if soil else None, tangent_at_speed_limit))


@pytest.mark.parametrize("case", sorted(CASES))
def test_load_aware_toppra_is_within_one_percent_of_the_phase_plane_optimum(machine, case):
    tip_path, payload, soil = CASES[case]
    soil = SOILS[soil] if soil else None
    oracle = _optimum(machine, case)
    problem = PlanProblem(machine, CartesianPath((tip_path,), "digging"), RodLimits.of(machine),
                          load=Load(payload, soil))
    ours = plan(problem, "toppra").duration
    # within 1 % of the optimum under the rows, or shorter: where an outlet chamber's row binds
    # (the 450 kg digs), TOPP-RA is planned under the limits themselves, which those rows (a
    # tangent, the friction's bound) hold conservatively (``test_exact_outlet``: against the
    # optimum under the exact limits)
    assert ours <= 1.01 * oracle, (ours, oracle)
    assert ours >= (0.95 if "450" in case else 0.99) * oracle, (ours, oracle)


OUTLET_CASES = ("digging, 450 kg", "digging, 450 kg, soil I")


@pytest.mark.parametrize("method", ["min_jerk", "jerk_limited"])
@pytest.mark.parametrize("case", OUTLET_CASES)
def test_optimisers_under_a_binding_outlet_limit_are_within_fifteen_percent_of_the_optimum(
        machine, case, method):
    """A full bucket lowered: the outlet chamber's rows change sharply along the path (a notch
    in the speed limit, where the tangent's slope grows a thousandfold within 0.02 of s), so the
    NLP's rows, frozen at its knots and middles, must follow the points as they move. Within 15 %
    of the phase-plane optimum under the same limits (soil I with 450 kg was 2.1x and 4.4x it,
    stretched by the dense re-check), and within every dynamic limit on a grid 20 times denser
    than the samples by the oracles: Pinocchio's RNEA (``test_load_rows.oracle_ratios``) and the
    chamber balance (``outlet_oracle.outlet_speed``)."""
    _check_against_the_optimum(machine, case, method, 1.15)


def test_jerk_limited_on_the_shallower_cut_with_a_full_bucket_in_soil_i_settles(machine):
    """The 0.3 m cut with 450 kg in soil I: the boom's outlet-speed row has a V-shaped notch
    (the tangent at the load at rest meeting the one at the rod speed limit) that the NLP's
    points stepped over. Lowering the bounds of the two points around the breach did not follow
    the points as they moved: the passes did not settle and the dense re-check stretched the
    plan 1.19x (2.004 s, +33.6 % over the optimum; 1.868 s, +24.5 %, before the rows' scale
    changed). With the breached row anchored at the notch it plans 1.613 s (+7.6 %): within
    10 % of the phase-plane optimum, within every limit by the oracles."""
    _check_against_the_optimum(machine, "digging 0.3 m, 450 kg, soil I", "jerk_limited", 1.10)


def _check_against_the_optimum(machine, case: str, method: str, within: float) -> None:
    """``method``'s plan of ``case`` no shorter than the phase-plane optimum and at most
    ``within`` times it, within every dynamic limit on a grid 20 times denser than its samples
    by the oracles."""
    tip_path, payload, soil = CASES[case]
    load = Load(payload, SOILS[soil] if soil else None)
    problem = PlanProblem(machine, CartesianPath((tip_path,), "digging"), RodLimits.of(machine),
                          load=load, budget_s=120.0)
    result = plan(problem, method)
    # the NLP's rows take the outlet tangent at the rod speed limit's load: within ``within``
    # of the optimum under those, never below the optimum under the planner's exact-tangent rows
    oracle = _optimum(machine, case, tangent_at_speed_limit=True)
    assert _optimum(machine, case) <= result.duration <= within * oracle, (result.duration,
                                                                          oracle)
    dense = plan(dataclasses.replace(problem, sample_time=problem.sample_time / 20,
                                     max_samples=10**7), method)
    assert dense.duration == result.duration
    j = dense.joints
    force, valve = oracle_ratios(machine, load, j.q, j.qd, j.qdd)
    assert force.max() <= 1 + 1e-9 and valve.max() <= 1 + 1e-9, (force.max(axis=0),
                                                                  valve.max(axis=0))
    params = HydraulicParameters.from_machine(machine)
    lever = rod_levers(machine, j.q)
    required = oracle_forces(machine, load, j.q, j.qd, j.qdd)
    worst = 0.0
    for k, cyl in enumerate(machine_cylinders(machine)):
        for v, f in zip(lever[:, k] * j.qd[:, k], required[:, k]):
            if v != 0.0:
                worst = max(worst, abs(v) / outlet_speed(cyl, params, f if v < 0 else -f,
                                                         v < 0))
    assert worst <= 1 + 1e-9, worst
