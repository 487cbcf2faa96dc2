"""The outlet chamber's relief: the planners' steady outlet speed against the plant's own chamber
flows, plans that keep it on a dense grid, and the plant that then opens no port relief.

References: the plant's compiled ``chamber_flow`` (the valve, leakage and seal flows the
simulation integrates), solved here for steady states with scipy; the simulation itself; the
phase-plane oracle of ``test_time_optimal_with_load.py`` builds these rows on its own
(``outlet_oracle.py``).
"""

import dataclasses

import numpy as np
import pytest
from scipy.optimize import brentq

from planning.constraints import PRESSURE_MARGIN
from planning.constraints.base import RodMotion
from planning.dynamics.load import Load
from planning.planners import plan
from planning.planners.problem import CartesianPath, PlanProblem, RodLimits
from planning.paths.tip_paths import ParabolaPath
from planning.simulation.closed_loop import simulate
from planning.simulation.hydraulics import (HydraulicParameters, circuit_constants,
                                            chamber_flow, machine_cylinders,
                                            outlet_limited_speed)
from tests.planning.dynamics.outlet_oracle import outlet_speed

DIGGING = ParabolaPath((3.6, -1.1), (1.6, -1.1), 0.5, (-1.9198621771937625, -np.pi))


def _steady_outlet_pressure(cyl, params, speed, force, retracting):
    """The outlet chamber's steady pressure (Pa) at rod ``speed`` (m/s, > 0) and net force
    (N): the opening and outlet pressure at which the plant's chamber flows match the rod's
    displacement in both chambers, with the inlet pressure from the force balance."""
    constants = circuit_constants(params)
    a_out, a_in = ((cyl.piston_area, cyl.annulus_area) if retracting
                   else (cyl.annulus_area, cyl.piston_area))
    load = force if retracting else -force

    def inlet(p_out):
        return (p_out * a_out - load) / a_in

    def opening_for_outlet(p_out):
        # the outlet chamber shrinks: its net inflow is -a_out speed; chamber_flow is linear
        # in the opening, so two evaluations give it
        other = inlet(p_out)
        q0, _ = chamber_flow(p_out, other, False, 0.0, constants)
        q1, _ = chamber_flow(p_out, other, False, 1.0, constants)
        return (-a_out * speed - q0) / (q1 - q0)

    def inlet_mismatch(p_out):
        other = inlet(p_out)
        flow, _ = chamber_flow(other, p_out, True, opening_for_outlet(p_out), constants)
        return flow - a_in * speed

    lowest = max(params.tank_pressure_pa, load / a_out) + 1.0
    return brentq(inlet_mismatch, lowest, params.port_relief_pressure_pa - 1.0, xtol=1.0)


@pytest.mark.parametrize("retracting", [True, False])
def test_outlet_speed_is_where_the_plants_steady_outlet_pressure_reaches_the_limit(
        machine, retracting):
    params = HydraulicParameters.from_machine(machine)
    limit = PRESSURE_MARGIN * params.port_relief_pressure_pa
    checked = 0
    for cyl in machine_cylinders(machine):
        for force in np.linspace(0.5, 1.4, 19) * limit * cyl.annulus_area:
            force = force if retracting else -force
            speed = float(outlet_limited_speed(cyl.piston_area, cyl.annulus_area, params, force,
                                               limit, not retracting))
            assert speed == pytest.approx(outlet_speed(cyl, params, abs(force), retracting),
                                          rel=1e-9)
            if not 0.0 < speed < 1.0:
                continue
            checked += 1
            at = _steady_outlet_pressure(cyl, params, speed, force, retracting)
            assert at == pytest.approx(limit, rel=1e-6)
            # slower stays below, faster goes above
            assert _steady_outlet_pressure(cyl, params, 0.8 * speed, force, retracting) < limit
            assert _steady_outlet_pressure(cyl, params, 1.2 * speed, force, retracting) > limit
    assert checked >= 3 if retracting else True


@pytest.fixture(scope="module")
def heavy_plans(machine):
    problem = PlanProblem(machine, CartesianPath((DIGGING,), "digging"), RodLimits.of(machine),
                          load=Load(450.0), budget_s=60.0)
    return problem, {method: plan(problem, method) for method in METHODS}


METHODS = ("quintic", "lspb", "toppra", "min_jerk", "jerk_limited")


@pytest.mark.parametrize("method", METHODS)
def test_plans_keep_the_outlet_speed_on_a_dense_grid(machine, heavy_plans, method):
    problem, plans = heavy_plans
    result = plans[method]
    dense = plan(dataclasses.replace(problem, duration=result.duration,
                                     sample_time=problem.sample_time / 20, max_samples=10**7),
                 method)
    from planning.constraints import rod_motion
    motion: RodMotion = rod_motion(machine, problem.load, dense.joints.q, dense.joints.qd,
                                   dense.joints.qdd)
    params = HydraulicParameters.from_machine(machine)
    worst = 0.0
    for j, cyl in enumerate(machine_cylinders(machine)):
        for v, force in zip(motion.velocity[:, j], motion.force[:, j]):
            if v == 0.0:
                continue
            allowed = outlet_speed(cyl, params, force if v < 0 else -force, v < 0)
            worst = max(worst, abs(v) / allowed)
    assert worst <= 1 + 1e-9, worst


@pytest.mark.parametrize("method", METHODS)
def test_a_full_bucket_lowered_opens_no_port_relief(machine, heavy_plans, method):
    problem, plans = heavy_plans
    run = simulate(machine, plans[method].joints, controller="tuned", payload_kg=450.0)
    params = HydraulicParameters.from_machine(machine)
    peak = max(run.cylinders.pressure_piston.max(), run.cylinders.pressure_rod.max())
    assert not run.summary.relief_opened.any()
    assert peak < params.port_relief_pressure_pa
