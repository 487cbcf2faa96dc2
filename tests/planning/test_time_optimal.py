"""TOPP-RA: no plan along the same path is faster, none of its samples breaks a limit."""

import numpy as np
import pytest

from planning.errors import Unreachable
from planning.kinematics.cylinders import cylinder_motion
from planning.kinematics.tip import tip_pose
from planning.paths.tip_paths import LinePath, ParabolaPath
from planning.planners import plan
from planning.planners.problem import CartesianPath, JointPath, PlanProblem, RodLimits
from tests.plan_checks import assert_valid_plan
from tests.planning.test_linkage import random_joints
from tests.planning.test_paths import DIGGING, LEVELLING


def problem_for(machine, path, **limits):
    return PlanProblem(machine=machine, path=path, limits=RodLimits.of(machine, **limits))


def random_reachable_paths(machine, count, seed=11):
    rng = np.random.default_rng(seed)
    paths = []
    while len(paths) < count:
        q = random_joints(machine, 2, seed=int(rng.integers(1 << 30)))
        paths.append(JointPath(q))
        (x0, y0, psi0), (x1, y1, psi1) = tip_pose(machine, q)
        for candidate in (LinePath((x0, y0), (x1, y1), (psi0, psi1)),
                          ParabolaPath((x0, y0), (x1, y1), 0.2, (psi0, psi1))):
            try:
                plan(problem_for(machine, CartesianPath((candidate,))), "quintic")
            except Unreachable:
                continue
            paths.append(CartesianPath((candidate,)))
    return paths[:count]


def test_toppra_is_never_slower_than_quintic_or_lspb(machine):
    paths = [CartesianPath((LEVELLING,)), CartesianPath((DIGGING,))]
    paths += random_reachable_paths(machine, 8)
    for path in paths:
        problem = problem_for(machine, path)
        fastest = plan(problem, "toppra").duration
        for method in ("quintic", "lspb"):
            assert fastest <= plan(problem, method).duration * (1 + 1e-9), (path, method)


@pytest.mark.parametrize("path", [CartesianPath((LEVELLING,)), CartesianPath((DIGGING,)),
                                  JointPath(np.radians([[0, -90, -60], [20, -60, -20],
                                                        [-10, -100, -90]]))])
def test_toppra_plans_hold_every_limit_on_a_dense_recheck(machine, path):
    problem = problem_for(machine, path)
    result = plan(problem, "toppra")
    assert_valid_plan(problem, result, "toppra")
    report = result.diagnostics.toppra[0]
    assert 1.0 <= report.retimed_by < 1.05


def test_some_limit_is_nearly_active_at_almost_every_sample(machine):
    problem = problem_for(machine, CartesianPath((DIGGING,)))
    result = plan(problem, "toppra")
    _, velocity, acceleration = cylinder_motion(machine, result.joints.q, result.joints.qd,
                                                result.joints.qdd)
    ratio = np.maximum(np.max(np.abs(velocity) / problem.limits.max_speed, axis=1),
                       np.max(np.abs(acceleration) / problem.limits.max_acceleration, axis=1))
    assert np.mean(ratio > 0.9) > 0.9


@pytest.mark.parametrize("method", ["quintic", "lspb", "toppra"])
def test_direction_limits_and_pump_flow_hold_for_every_method(machine, method):
    path = CartesianPath((DIGGING,))
    free = plan(problem_for(machine, path), method)
    limited_problem = problem_for(machine, path, max_retract_speed=[None, 0.2, None],
                                  max_extend_speed=[0.05, None, None],
                                  max_pump_flow=0.5 * free.peaks.pump_flow)
    limited = plan(limited_problem, method)
    assert_valid_plan(limited_problem, limited, method)
    _, velocity, _ = cylinder_motion(machine, limited.joints.q, limited.joints.qd,
                                     limited.joints.qdd)
    assert np.max(-velocity[:, 1]) <= 0.2 * (1 + 1e-9)
    assert np.max(velocity[:, 0]) <= 0.05 * (1 + 1e-9)
    assert limited.peaks.pump_flow <= 0.5 * free.peaks.pump_flow * (1 + 1e-9)
    assert limited.duration > free.duration


@pytest.mark.parametrize("path", [CartesianPath((LEVELLING,)), CartesianPath((DIGGING,))])
def test_toppra_is_much_shorter_than_the_other_laws_on_the_presets(machine, path):
    problem = problem_for(machine, path)
    result = plan(problem, "toppra")
    for method in ("quintic", "lspb"):
        assert result.duration < 0.95 * plan(problem, method).duration
