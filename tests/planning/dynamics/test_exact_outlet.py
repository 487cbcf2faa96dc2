"""Every method plans the outlet chamber's limit (and the seal friction) exactly, not by its rows'
conservative tangent: the quintic's and LSPB's shortest durations and load-aware TOPP-RA's
against independent references under the exact limits (``exact_limits_oracle``: the tests'
own inverse kinematics and geometry, Pinocchio's RNEA on the URDF, the exact friction, the
chamber balance), and every returned plan within every exact limit on its continuous motion.

Before (main at ``170d9c6``, findings F29, F30, F32): `paper-digging` with 450 kg, the quintic
2.5427 s against 2.2958 s under the exact limits (+10.8 %); LSPB 1.34654 s against 1.33544 s with
200 kg (+0.83 %), 1.75755 against 1.75219 s with 450 kg; TOPP-RA 1.4711 s against 1.4280 s
(+3.0 %).
"""

import dataclasses

import numpy as np
import pytest

from planning.constraints import FORCE_MARGIN, VALVE_MARGIN
from planning.dynamics.load import Load
from planning.planners import plan
from planning.planners.problem import CartesianPath, PlanProblem, RodLimits
from planning.simulation.hydraulics import (HydraulicParameters, machine_cylinders,
                                            open_valve_speed_squared)
from tests.oracles import cylinder_lengths
from tests.planning.dynamics.exact_limits_oracle import (PathTerms, outlet_speeds,
                                                         phase_plane_shortest,
                                                         quintic_shortest, trapezoid_shortest)
from tests.planning.dynamics.test_force_peaks import _forces
from tests.planning.dynamics.urdf_model import urdf_model
from tests.planning.test_paths import DIGGING


def _problem(machine, payload):
    return PlanProblem(machine, CartesianPath((DIGGING,), "digging"), RodLimits.of(machine),
                       load=Load(payload), budget_s=60.0)


def _exact_ratios(machine, payload, motion, t):
    """(M,) the largest of the force, valve and outlet ratios (value over its planned limit) of
    the returned motion at times ``t``: RNEA on the URDF with own levers and exact friction
    (``test_force_peaks._forces``), the simulator's valve law, the chamber balance's w(L)."""
    params = HydraulicParameters.from_machine(machine)
    relief = params.relief_pressure_pa
    q, qd = motion.at(np.atleast_1d(t))[:2]
    force = _forces(machine, urdf_model(machine, payload), motion, t)
    lever = np.column_stack([(cylinder_lengths(machine, q + 1e-6 * e)[:, j]
                              - cylinder_lengths(machine, q - 1e-6 * e)[:, j]) / 2e-6
                             for j, e in enumerate(np.eye(3))])
    v = lever * qd
    worst = np.zeros(len(q))
    for j, cyl in enumerate(machine_cylinders(machine)):
        f, vj = force[:, j], v[:, j]
        limit = np.where(f >= 0, FORCE_MARGIN * relief * cyl.piston_area,
                         FORCE_MARGIN * relief * cyl.annulus_area)
        opened = np.where(vj >= 0, open_valve_speed_squared(cyl, params, f, True),
                          open_valve_speed_squared(cyl, params, f, False))
        w = np.where(vj < 0, outlet_speeds(cyl, params, f, True),
                     outlet_speeds(cyl, params, -f, False))
        with np.errstate(divide="ignore", invalid="ignore"):
            valve = np.abs(vj) / (VALVE_MARGIN * np.sqrt(np.maximum(opened, 0.0)))
            outlet = np.abs(vj) / w
        moving = vj != 0
        worst = np.maximum.reduce([worst, np.abs(f) / limit, np.where(moving, valve, 0.0),
                                   np.where(moving, outlet, 0.0)])
    return worst


def _worst_exact(machine, payload, motion) -> float:
    """The largest exact ratio of the motion: 20,001 times, then nested grids around the
    largest three local maxima."""
    t = np.linspace(0.0, motion.duration, 20_001)
    values = _exact_ratios(machine, payload, motion, t)
    best = float(values.max())
    peaks = [k for k in np.argsort(-values)[:200]
             if 0 < k < t.size - 1 and values[k] >= values[k - 1] and values[k] >= values[k + 1]]
    for k in peaks[:3]:
        around = t
        for _ in range(3):
            around = np.linspace(around[max(k - 1, 0)], around[min(k + 1, around.size - 1)],
                                 201)
            found = _exact_ratios(machine, payload, motion, around)
            k = int(np.argmax(found))
            best = max(best, float(found[k]))
    return best


@pytest.fixture(scope="module")
def plans(machine):
    return {(method, payload): plan(_problem(machine, payload), method)
            for method, payload in (("quintic", 450.0), ("lspb", 200.0), ("lspb", 450.0),
                                    ("toppra", 450.0))}


@pytest.mark.parametrize("method, payload", [("quintic", 450.0), ("lspb", 200.0),
                                             ("lspb", 450.0), ("toppra", 450.0)])
def test_each_plan_holds_every_exact_limit_on_its_motion(machine, plans, method, payload):
    worst = _worst_exact(machine, payload, plans[method, payload].motion)
    assert worst <= 1.0 + 1e-9, worst
    # and it is at a limit (the shortest of its shape): within 1e-3 of one
    assert worst >= 1.0 - 1e-3, worst


def test_the_quintic_with_a_full_bucket_is_its_shortest_under_the_exact_limits(machine, plans):
    """Its shape is fixed: the shortest T by bisection under the exact limits at 2,001 points
    (F29: 2.2958 s; the rows' tangent gave 2.5427 s)."""
    terms = PathTerms.of(machine, DIGGING, 450.0, 2001)
    reference = quintic_shortest(terms, 1.0, 4.0)
    duration = plans["quintic", 450.0].duration
    assert duration == pytest.approx(reference, rel=1e-3), (duration, reference)


def test_lspb_is_within_a_tenth_of_a_percent_of_a_brute_force_trapezoid(machine, plans):
    """The brute force over the trapezoid's shape under the exact limits at 501 points of s,
    with 200 kg (F30: 1.3354 s at 2,001 points; LSPB was 1.3465 s; with 450 kg, 1.7522 against
    1.7576 s, the same search run by hand: see the README); shorter is fine (the motion holds
    every limit, the test above)."""
    terms = PathTerms.of(machine, DIGGING, 200.0, 501)
    reference = trapezoid_shortest(terms)
    duration = plans["lspb", 200.0].duration
    assert duration <= reference * (1.0 + 1e-3), (duration, reference)


def test_load_aware_toppra_is_within_one_percent_of_the_exact_phase_plane_optimum(machine,
                                                                                 plans):
    """The phase plane under the exact limits at 1,001 points (F32: 1.4280 s at 2,001 and
    4,001; TOPP-RA was 1.4711 s, +3.0 %). The reference's profile itself crosses the outlet
    limit between its points (explicit steps, F32's caveat), so it is a little optimistic: the
    goal is 1 %, and TOPP-RA's plan is within 0.5 % of it."""
    terms = PathTerms.of(machine, DIGGING, 450.0, 1001)
    reference = phase_plane_shortest(terms)
    duration = plans["toppra", 450.0].duration
    assert duration <= reference * 1.005, (duration, reference)
    assert duration >= reference * (1.0 - 1e-3), (duration, reference)


def test_toppra_given_durations_plan_or_name_the_durations_that_do(machine):
    """TOPP-RA with 450 kg (the review's R12): its exact law (about 1.433 s) breaks the outlet
    limit when slowed down a little (slower lowering raises the outlet's pressure), and from its
    first law's duration (about 1.471 s) on that law is stretched instead. A duration between
    them that the exact law cannot keep is refused naming the duration from which it plans
    (value below limit, so a client reading `limit` knows what to send), and that duration and
    any longer one plan within every exact limit (the reference above)."""
    from planning.errors import Infeasible

    shortest = plan(_problem(machine, 450.0), "toppra").duration
    refused = []
    for duration in (shortest * 1.01, shortest * 1.02, shortest * 1.025):
        problem = dataclasses.replace(_problem(machine, 450.0), duration=duration)
        try:
            result = plan(problem, "toppra")
        except Infeasible as error:
            assert error.field == "duration" and error.value == duration
            assert error.limit > duration
            refused.append(error.limit)
            continue
        assert result.duration == pytest.approx(duration, rel=1e-9)
        assert _worst_exact(machine, 450.0, result.motion) <= 1.0 + 1e-9
    for limit in refused:
        result = plan(dataclasses.replace(_problem(machine, 450.0), duration=limit), "toppra")
        assert _worst_exact(machine, 450.0, result.motion) <= 1.0 + 1e-9


def test_an_outlet_beyond_its_limit_at_rest_has_an_unbounded_ratio(client, machine):
    """A kinematic plan (dynamics off) lowering 900 kg (the review's R6): where even a boom at
    rest is beyond its outlet limit (w = 0 by the chamber balance of the reference), the ratio
    of rod speed to w is unbounded, and the summary says null (it reported a finite L / L_zero
    the motion next to that edge exceeds)."""
    from planning.planners.problem import JointPath

    waypoints = [[0.3491, -1.0472, -0.3491], [0.0, -1.5708, -1.0472]]
    result = plan(PlanProblem(machine, JointPath(np.array(waypoints)), RodLimits.of(machine),
                              load=Load(900.0), dynamic_limits=False), "toppra")
    params = HydraulicParameters.from_machine(machine)
    boom = machine_cylinders(machine)[0]
    force, velocity = result.forces[:, 0], result.cylinders.velocity[:, 0]
    retracting = velocity < 0
    w = np.where(retracting, outlet_speeds(boom, params, force, True),
                 outlet_speeds(boom, params, -force, False))
    assert np.any((velocity != 0) & (w == 0))
    assert result.force_peaks.peak_outlet_ratio[0] == np.inf
    answer = client.post("/plan", json={"path": {"kind": "joint", "waypoints": waypoints},
                                        "method": "toppra", "limits": {"dynamics": False},
                                        "load": {"payload": 900}})
    assert answer.status_code == 200, answer.text
    assert answer.json()["summary"]["cylinders"]["boom"]["peak_outlet_ratio"] is None
