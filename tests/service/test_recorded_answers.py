"""Main's answers against those recorded with the code of commit 185ea8b, before issue 13's
redesign (``record_answers.py``): where the maths is unchanged, the same answers bit for bit.

Recorded (``record_answers.CASES``): quintics through joint waypoints and along Cartesian paths
with a duration given, from rest and moving, and every /kinematics conversion. Bit for bit:
sample times, joint motion, tip poses, cylinder lengths and the pins. One documented exception:
the rod velocities and accelerations of a plan along a Cartesian path (a path q(s) with a time
law) are compared to 1e-9 of their scale. At 185ea8b they were interpolated from a cubic spline
of the path's rod coefficients (within 5e-10 relative, its docstring said); issue 12 (commit
207677e, "the dense re-check runs on the trajectory actually returned") made them exact, by the
linkage's chain rule on the joint motion returned. They differ from the recording by at most
2e-10 of their scale (levelling), 5e-13 (digging, spline); the joint motion they come from is
the same to the bit.

Not recorded, because later issues changed those answers on purpose (each found by recording
them too and comparing): the shortest durations of every method (issue 12 item 2: exact peaks,
a 1e-9 margin instead of 1e-5 on a grid; and since issue 14 the default request plans within
the dynamic limits, `limits.dynamics: false` gives the kinematic plan back to 1e-5), LSPB (item
4: the shortest trapezoid, blends set by where each limit binds, so a given duration gives
another trapezoid too), TOPP-RA (item 3: a new grid and local refinement), min_jerk (item 5:
another discretisation), and Cartesian paths in several segments (their segments share a given
duration in proportion to their shortest durations, which item 2 changed).
"""

import json

import numpy as np
import pytest

from tests.service.record_answers import CASES, FIXTURE, kept

RATES_OF_A_PATH = ("velocity", "acceleration")
"""Cylinder series of a Cartesian plan compared to ``PATH_RATE_TOLERANCE`` (see above)."""
PATH_RATE_TOLERANCE = 1e-9


@pytest.fixture(scope="module")
def recorded() -> dict:
    return json.loads(FIXTURE.read_text())


def _leaves(value, prefix=""):
    if isinstance(value, dict):
        for key, inner in value.items():
            yield from _leaves(inner, f"{prefix}.{key}" if prefix else key)
    else:
        yield prefix, value


def test_every_case_was_recorded(recorded):
    assert sorted(recorded) == sorted(CASES)


@pytest.mark.parametrize("case", sorted(CASES))
def test_same_answer_as_recorded(client, recorded, case):
    endpoint, body = CASES[case]
    response = client.post(endpoint, json=body)
    assert response.status_code == 200, response.text
    got = dict(_leaves(kept(endpoint, response.json())))
    want = dict(_leaves(recorded[case]))
    assert set(want) <= set(got)       # fields added since (rod forces) are not compared
    cartesian = endpoint == "/plan" and body["path"]["kind"] != "joint"
    for name, value in want.items():
        if value is None:
            assert got[name] is None, name
            continue
        expected, actual = np.asarray(value, dtype=float), np.asarray(got[name], dtype=float)
        if cartesian and name.startswith("cylinders.") and name.endswith(RATES_OF_A_PATH):
            np.testing.assert_allclose(actual, expected, rtol=0, err_msg=name,
                                       atol=PATH_RATE_TOLERANCE * np.abs(expected).max())
        else:
            np.testing.assert_array_equal(actual, expected, err_msg=name)
