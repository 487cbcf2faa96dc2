"""The quintic's and min_jerk's dynamic limits hold between grid points: the stretch a plan is
given is the exact peak of what the limits' rows ask for along its motion
(``load_limits.motion_stretch``), not the largest on a grid, so a grid that misses the peak no
longer lets a plan over a limit. A coarse grid (4 points per segment or interval: it misses the
cylinder-force peak, and with it, before, the plans broke the limit by 1-3 %) stands for a peak
narrower than the planner's grid.

Reference: Pinocchio's RNEA on the URDF at the returned motion, mapped to rod forces by
vector-geometry levers, plus the seal friction (``test_force_peaks._forces``), on a grid of
20,001 times and then nested grids around the largest ratio to the planned force limit
(``FORCE_MARGIN`` x relief pressure x piston area extending, x annulus area retracting).
"""

import importlib

import numpy as np
import pytest

from planning.constraints import FORCE_MARGIN
from planning.dynamics.load import Load
from planning.planners import path_following, plan
from planning.planners.load_limits import motion_stretch
from planning.planners.problem import CartesianPath, JointPath, PlanProblem, RodLimits
from tests.planning.dynamics.test_force_peaks import _forces
from tests.planning.dynamics.urdf_model import urdf_model
from tests.planning.test_paths import DIGGING, LEVELLING

PAYLOAD = 450.0
WAYPOINTS = np.array([[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491]])
"""A joint move whose boom force sets the shortest duration with a full bucket."""


def _force_ratio_peak(machine, model, motion) -> float:
    """The largest required force over the planned limit in its direction, by brute force."""
    relief = machine.extras["relief_pressure_pa"]
    extend = FORCE_MARGIN * relief * np.array([c.piston_area for c in machine.cylinders])
    retract = FORCE_MARGIN * relief * np.array([c.annulus_area for c in machine.cylinders])

    def ratios(t):
        force = _forces(machine, model, motion, t)
        return np.where(force >= 0, force / extend, -force / retract).max(axis=1)

    t = np.linspace(0.0, motion.duration, 20_001)
    for _ in range(4):
        values = ratios(t)
        k = int(np.argmax(values))
        t = np.linspace(t[max(k - 1, 0)], t[min(k + 1, t.size - 1)], 201)
    return float(values.max())


@pytest.mark.parametrize("method, grid", [("quintic", "LOAD_POINTS_PER_SEGMENT"),
                                          ("min_jerk", "DENSE_PER_INTERVAL")])
def test_a_grid_that_misses_the_force_peak_lets_no_plan_over_the_limit(machine, monkeypatch,
                                                                        method, grid):
    monkeypatch.setattr(importlib.import_module(f"planning.planners.{method}"), grid, 4)
    problem = PlanProblem(machine, JointPath(WAYPOINTS), RodLimits.of(machine),
                          load=Load(PAYLOAD), budget_s=60.0)
    _assert_at_the_force_limit(machine, plan(problem, method), PAYLOAD)


def _assert_at_the_force_limit(machine, result, payload):
    """The plan's force ratio peak, by the RNEA reference, within the limit (to 1e-9) and
    within 0.5 % of it, and the summary's the same to 1e-6."""
    peak = _force_ratio_peak(machine, urdf_model(machine, payload), result.motion)
    assert peak <= 1.0 + 1e-9, peak
    # the force limit sets the duration: the plan is not slowed down past it (the rows bound
    # the seal friction from above, by up to 0.3 % of the relief force)
    assert peak >= 1.0 - 5e-3, peak
    # and the summary's force ratios are the motion's, to the reference's 1e-6
    summary = (result.force_peaks.peak_force_ratio / FORCE_MARGIN).max()
    assert summary == pytest.approx(peak, rel=1e-6)


def _lift(machine):
    """A vertical Cartesian lift of 1.2 m from the tip pose at ``WAYPOINTS[0]``, the bucket
    angle held: with 900 kg the boom's extending force sets the shortest duration."""
    from planning.kinematics.tip import tip_pose
    from planning.paths.tip_paths import LinePath

    x, y, psi = tip_pose(machine, WAYPOINTS[:1])[0]
    return CartesianPath((LinePath((x, y), (x, y + 1.2), (psi, psi)),))


@pytest.mark.parametrize("method, path, payload, missed", [
    ("lspb", "joint", PAYLOAD, False), ("lspb", "lift", 900.0, False),
    ("quintic", "lift", 900.0, True), ("jerk_limited", "lift", 900.0, False)])
def test_a_path_following_grid_that_misses_the_force_peak_lets_no_plan_over_the_limit(
        machine, monkeypatch, method, path, payload, missed):
    """The same for the methods that follow a path with a time law (LSPB, the Cartesian
    quintic, jerk_limited: ``path_following.law_stretch``): 4 times of the law (and both sides
    of its switches) bracket the dynamic limits' maxima, which are refined between them. On the
    lift the quintic's largest need on those times alone is 6 % short of the peak (``missed``:
    checked); LSPB's force peaks lie at its switches, where its acceleration jumps."""
    monkeypatch.setattr(path_following, "STRETCH_POINTS", 4)
    geometry = JointPath(WAYPOINTS) if path == "joint" else _lift(machine)
    problem = PlanProblem(machine, geometry, RodLimits.of(machine), load=Load(payload),
                          budget_s=60.0)
    result = plan(problem, method)
    _assert_at_the_force_limit(machine, result, payload)
    if missed:      # the grid alone would have let the plan over the limit
        (piece,) = result.motion.pieces
        grid = motion_stretch(problem, path_following.unit_motion(piece.path, piece.law),
                              path_following.dense_times(piece.law, 4), floor=None)
        assert grid < result.duration * (1.0 - 1e-2), (grid, result.duration)


def test_a_moving_start_quintic_is_not_refused_for_a_pose_only_a_trial_duration_visits(machine):
    """From a moving state the quintic's spline changes shape with its duration, and trial
    durations of its search overshoot to poses where gravity alone breaks the boom's relief
    force. Such a trial fails; it does not end the search: the plan (a case of the attack, with
    tightened limits) is found, and by RNEA on the URDF its forces keep well within the limit,
    so its duration is the kinematic one. It was refused, "no speed makes this path feasible",
    at a pose the plan never visits."""
    from application.convert import plan_problem
    from application.schemas.plan import PlanRequest
    from application.settings import ApplicationSettings

    body = {"method": "quintic", "path": {"kind": "joint", "waypoints": [
        [-0.8771660468839977, -1.9587368698325855, -2.2348493006622725],
        [-0.7228038579927984, -2.0679299896732095, -2.2772207645884386],
        [0.2977813759028465, -1.2919004113082506, -0.610621251161432],
        [-1.2159479538120372, -1.7656600518812562, -0.352846425413218]]},
        "limits": {"max_speed": {"boom": 0.10793365818797476, "stick": 0.18658143199962157,
                                 "bucket": 0.28529601451495196},
                   "max_acceleration": 0.8609786774169321,
                   "max_pump_flow": 0.0006394879889933425},
        "start_velocity": {"boom": 0.08775295966453676, "stick": -0.10087378419859512,
                           "bucket": -0.06547189582389527},
        "start_acceleration": {"boom": 0.029130324114216753, "stick": 0.023114226778998857,
                               "bucket": 0.03839524357624402}}
    settings = ApplicationSettings(plan_budget_s=60.0)

    def planned(dynamics: bool):
        request = PlanRequest.model_validate({**body, "limits": {**body["limits"],
                                                                 "dynamics": dynamics}})
        return plan(plan_problem(request, machine, settings), "quintic")

    loaded, kinematic = planned(True), planned(False)
    peak = _force_ratio_peak(machine, urdf_model(machine, 0.0), loaded.motion)
    assert peak < 0.6, peak
    assert loaded.motion.duration == pytest.approx(kinematic.motion.duration, rel=1e-6)


@pytest.mark.parametrize("tip_path", [DIGGING, LEVELLING], ids=["digging", "levelling"])
@pytest.mark.parametrize("payload", [0.0, 200.0, 450.0])
def test_toppra_keeps_its_dynamic_rows_between_its_dense_points(machine, tip_path, payload):
    """TOPP-RA's load stretch is exact: by brute force on the returned motion (20,001 times,
    refined: ``test_exact_outlet._worst_exact``, Pinocchio's RNEA on the URDF, the exact
    friction, the valve law and the chamber balance), no dynamic limit is crossed. Where its
    dense check asked for a stretch the plan took that grid's largest: the 450 kg dig was
    1.47025 s where its boom force row asks for 1.47113 s (5.9e-4 over its rows), the empty dig
    4.6e-7 over. (The plans are held to the limits now, not to their rows, which bound the
    friction and the outlet chamber from the safe side: a plan may break a row and keep the
    limit, ``test_exact_outlet``.)"""
    from tests.planning.dynamics.test_exact_outlet import _worst_exact

    problem = PlanProblem(machine, CartesianPath((tip_path,)), RodLimits.of(machine),
                          load=Load(payload))
    result = plan(problem, "toppra")
    assert _worst_exact(machine, payload, result.motion) <= 1.0 + 1e-9


def test_the_exact_shortest_search_bisects_past_an_unbounded_ratio(monkeypatch):
    """The review's R3: where the short end's ratio is infinite (a valve that cannot move its
    rod), the secant step was inf / inf (NaN) and the answer NaN. With a ratio 1.5 s / T beyond
    an unbounded one below 1.2 s, the shortest duration holding it is 1.5 / (1 - margin) s."""
    import math

    from planning.planners import load_limits

    monkeypatch.setattr(load_limits, "law_ratio",
                        lambda problem, path, law, duration, times:
                        math.inf if duration < 1.2 else 1.5 / duration)
    found = load_limits.exact_law_shortest(None, None, None, None, 1.0, 2.0)
    expected = 1.5 / (1.0 - load_limits.EXACT_MARGIN)
    assert expected <= found <= expected * (1.0 + 2.0 * load_limits.EXACT_TOLERANCE)
