"""The typed plan report: frozen, and the answer's ``summary.diagnostics`` is its reported
fields."""

import dataclasses

import numpy as np
import pytest

from planning.planners import plan
from planning.planners.diagnostics import PlanDiagnostics, TrapezoidRates
from planning.planners.problem import JointPath, PlanProblem, RodLimits

WAYPOINTS = np.array([[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491]])


def test_frozen_and_none_is_not_reported():
    rates = TrapezoidRates(cruise_rate=1.0, blend_acceleration=2.0, blend_end=0.25,
                           blend_fraction=0.2)
    report = PlanDiagnostics(segment_durations=(1.5,), trapezoids=(rates,))
    with pytest.raises(dataclasses.FrozenInstanceError):
        report.max_path_error = 0.0
    assert report.reported() == {"segment_durations": [1.5], "trapezoids": [
        {"cruise_rate": 1.0, "blend_acceleration": 2.0, "blend_end": 0.25, "blend_fraction": 0.2}]}


def test_lspb_trapezoid_rates_match_the_samples(machine):
    """The reported cruise rate is the joint rate the samples show over the joint travel."""
    problem = PlanProblem(machine, JointPath(WAYPOINTS), RodLimits.of(machine), sample_time=0.001)
    result = plan(problem, "lspb")
    rates = result.diagnostics.trapezoids[0]
    travel = WAYPOINTS[1] - WAYPOINTS[0]
    cruising = np.max(np.abs(result.joints.qd), axis=0) / np.abs(travel)
    np.testing.assert_allclose(cruising, rates.cruise_rate, rtol=1e-9)
    assert result.diagnostics.segment_durations == pytest.approx((result.duration,))
    assert result.diagnostics.max_path_error is None        # a joint path: nothing to follow
