"""Issue 15's simulated goal: at the same duration, under the same controller, the jerk-limited
plan tracks at least twice as close as TOPP-RA's bang-bang plan stretched to it (rods and tooth):
the comparison of ``benchmarks.jerk_limited``'s simulation table, on its two paths of ours."""

import dataclasses

import numpy as np
import pytest

from application.convert import plan_problem
from application.schemas.plan import PlanRequest
from application.settings import ApplicationSettings
from planning.planners import plan
from planning.simulation import simulate

PATHS = {
    "joint move": {"kind": "joint", "waypoints": [[0.0, -1.5708, -1.0472],
                                                   [0.3491, -1.0472, -0.3491]]},
    "cartesian spline": {"kind": "cartesian", "waypoints": [[3.2, -1.0, -2.0], [2.5, -1.6, -2.5],
                                                            [1.6, -1.3, -2.9]]},
}


def _plan(machine, path: dict, method: str, **fields):
    request = PlanRequest.model_validate({"path": path, "method": method, **fields})
    problem = plan_problem(request, machine, ApplicationSettings.from_environment())
    return plan(dataclasses.replace(problem, budget_s=60.0), method)   # a loaded machine


def _peaks(machine, joints, controller) -> np.ndarray:
    """(5,) peak rod errors boom / stick / bucket and tooth x / y (m)."""
    s = simulate(machine, joints, controller=controller).summary
    return np.concatenate([s.max_abs_error, [s.tip_max_abs_error_x, s.tip_max_abs_error_y]])


@pytest.mark.parametrize("controller", ["tuned", "none"])
@pytest.mark.parametrize("name", sorted(PATHS))
def test_the_jerk_limited_plan_tracks_twice_as_close_as_toppra_at_its_duration(machine, name,
                                                                              controller):
    smooth = _plan(machine, PATHS[name], "jerk_limited")
    stretched = _plan(machine, PATHS[name], "toppra", duration=smooth.duration)
    assert stretched.duration == pytest.approx(smooth.duration, rel=1e-9)
    ratio = (_peaks(machine, smooth.joints, controller)
             / _peaks(machine, stretched.joints, controller))
    assert np.all(ratio <= 0.5), ratio
