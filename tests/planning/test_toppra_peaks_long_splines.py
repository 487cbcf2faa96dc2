"""TOPP-RA on long joint splines (found by an attack on main: 43 and 44 random waypoints): the
rod speeds of the motion returned stay within their limits, and the summary's peaks are those
of the motion, against an independent reference.

Reference: each cylinder's length by plain vector geometry of the pins (``tests/oracles.py``),
its gradient in the joint angles by central differences, times the joint rates of the returned
motion (``PlanResult.motion``) on a grid of 400,001 times, then the largest value refined on two
finer grids of 2,001 times around it (a peak may be a corner, where the acceleration switches).
"""

import json
from pathlib import Path

import numpy as np
import pytest

from application.convert import plan_problem
from application.schemas.plan import PlanRequest
from application.settings import ApplicationSettings
from planning.planners import plan
from tests.oracles import cylinder_lengths

CASES = json.loads((Path(__file__).parent / "data" / "long_joint_splines.json").read_text())


def _rod_velocity(machine, motion, t):
    q, qd = motion.at(np.atleast_1d(t))[:2]
    step = 1e-6
    velocity = np.zeros_like(q)
    for j in range(3):
        dq = np.zeros(3)
        dq[j] = step
        gradient = (cylinder_lengths(machine, q + dq) - cylinder_lengths(machine, q - dq)) \
            / (2 * step)
        velocity += gradient * qd[:, j:j + 1]
    return velocity


def _largest(machine, motion, sign, column):
    t = np.linspace(0.0, motion.duration, 400_001)
    for _ in range(3):
        values = sign * _rod_velocity(machine, motion, t)[:, column]
        k = int(np.argmax(values))
        t = np.linspace(t[max(k - 1, 0)], t[min(k + 1, t.size - 1)], 2001)
    return float(values[k])


@pytest.mark.parametrize("case", sorted(CASES))
def test_rod_speeds_of_long_splines_are_within_limits_and_their_peaks_exact(machine, case):
    request = PlanRequest.model_validate(CASES[case])
    result = plan(plan_problem(request, machine, ApplicationSettings()), "toppra")
    limits, peaks = result.limits, result.peaks
    for column in range(3):
        extend = _largest(machine, result.motion, 1.0, column)
        retract = _largest(machine, result.motion, -1.0, column)
        assert extend <= limits.max_extend_speed[column] * (1 + 1e-9)
        assert retract <= limits.max_retract_speed[column] * (1 + 1e-9)
        # the summary's peaks are the motion's (the reference's search is good to ~1e-10)
        assert peaks.extend_speed[column] == pytest.approx(extend, rel=1e-8)
        assert peaks.retract_speed[column] == pytest.approx(retract, rel=1e-8)
