"""The optimisation package: no web stack, and the last-resort plan of a rest-to-rest request."""

import subprocess
import sys

import numpy as np
import pytest

from planning.optimisation import driver, solve_joint_min_jerk
from tests.planning.optimisation.helpers import THREE, assert_within_limits


def test_the_optimisers_never_import_the_web_stack():
    code = ("import sys, planning.optimisation; print(any(m.split('.')[0] in "
            "('fastapi', 'pydantic', 'starlette') for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_when_every_solve_at_a_feasible_duration_fails_the_fastest_plan_is_slowed_down(
        machine, monkeypatch):
    original = driver._Run.verified

    def failing_at_given_durations(self, x0, duration, *args, **kwargs):
        plan, outcome = original(self, x0, duration, *args, **kwargs)
        return (None, outcome) if duration is not None else (plan, outcome)

    monkeypatch.setattr(driver._Run, "verified", failing_at_given_durations)
    result = solve_joint_min_jerk(machine, THREE, duration=2.5)
    assert result.status == driver.FALLBACK_STATUS
    assert result.duration == pytest.approx(2.5, abs=1e-12)
    assert result.time_stretch > 1.0 and result.shortest_duration < 2.5
    assert np.abs(result.sample(result.waypoint_times).q - THREE).max() < 1e-8
    assert_within_limits(machine, result)
