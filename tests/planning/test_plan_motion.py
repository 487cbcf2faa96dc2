"""Every plan's continuous motion (``PlanResult.motion``, a ``PlanMotion``): its samples are it at
the sample times, its derivatives are those of its angles (central finite differences, away from
the times where a time law may switch), it is continuous where the pieces meet, and the
simulator's reference is it (not a rebuild from coarse samples)."""

import numpy as np
import pytest

from planning.planners import plan
from planning.planners.problem import CartesianPath, JointPath, PlanProblem, RodLimits
from planning.paths.tip_paths import LinePath
from planning.simulation.reference import build_reference
from planning.trajectory import JointStates, JointTrajectory, PlanMotion
from tests.planning.simulation.helpers import make_plant

WAYPOINTS = np.array([[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491],
                      [0.1, -1.2, -0.5]])
LINE = CartesianPath((LinePath((3.5, -1.1), (1.5, -1.1), (-2.4435, -2.4435)),))
METHODS = ["quintic", "lspb", "toppra", "min_jerk", "jerk_limited"]


@pytest.fixture(scope="module", params=[(m, p) for m in METHODS for p in ("joint", "line")],
                ids=lambda mp: "-".join(mp))
def result(request, machine):
    method, path = request.param
    path = JointPath(WAYPOINTS) if path == "joint" else LINE
    return plan(PlanProblem(machine, path, RodLimits.of(machine), sample_time=0.01), method)


def _breaks(result) -> np.ndarray:
    """Where the jerk (or, for piecewise laws, a higher derivative) may jump: switch times and
    segment ends."""
    d = result.diagnostics
    return np.unique(np.concatenate([[0.0], np.cumsum(d.segment_durations),
                                     np.asarray(d.switch_times or (), dtype=float)]))


def test_the_samples_are_the_motion_at_the_sample_times(result):
    at = result.motion.at(result.joints.t)
    for got, sampled in zip(at, (result.joints.q, result.joints.qd, result.joints.qdd,
                                 result.joints.qddd)):
        np.testing.assert_array_equal(got, sampled)
    assert result.motion.duration == result.duration


def test_rates_are_the_derivatives_of_the_motion(result):
    """Central differences at the middle of each interval between break points, step 1e-5 of
    the interval (exact polynomials in between: the error is the step squared)."""
    breaks = _breaks(result)
    breaks = breaks[breaks <= result.duration]
    gaps = np.diff(breaks)
    keep = gaps > 1e-3
    middles = (breaks[:-1] + 0.5 * gaps)[keep]
    h = 1e-5 * gaps[keep][:, None]
    before, mid, after = (result.motion.at(middles + k * h[:, 0]) for k in (-1.0, 0.0, 1.0))
    scale = [np.abs(getattr(result.joints, f)).max() + 1e-9 for f in ("qd", "qdd", "qddd")]
    for i, name in enumerate(("qd", "qdd", "qddd")):
        difference = (after[i] - before[i]) / (2 * h)
        np.testing.assert_allclose(difference, mid[i + 1], rtol=0, atol=1e-5 * scale[i],
                                   err_msg=name)


def test_continuous_where_the_pieces_meet(result):
    """Angles and rates continuous at every segment end (rest-to-rest segments meet at rest)."""
    ends = np.cumsum(result.diagnostics.segment_durations)[:-1]
    for end in ends:
        left, right = result.motion.at(np.array([np.nextafter(end, 0.0), end]))[:2], \
            result.motion.at(np.array([end]))[:2]
        np.testing.assert_allclose(left[0][0], right[0][0], atol=1e-9)
        np.testing.assert_allclose(left[1][0], right[1][0], atol=1e-7)


def test_times_are_clipped_and_a_boundary_belongs_to_the_later_piece():
    first = lambda t: JointStates(*(np.full((t.size, 3), v) for v in (1.0, 2.0, 3.0, 4.0)))
    second = lambda t: JointStates(*(np.tile(t[:, None], 3) + v for v in (10.0, 0, 0, 0)))
    motion = PlanMotion(np.array([0.0, 1.0, 3.0]), (first, second))
    q = motion.at(np.array([-1.0, 0.5, 1.0, 2.0, 9.0])).q[:, 0]
    np.testing.assert_array_equal(q, [1.0, 1.0, 10.0, 11.0, 12.0])
    with pytest.raises(ValueError):
        PlanMotion(np.array([0.0, 1.0, 1.0]), (first, second))


@pytest.mark.parametrize("method", ["lspb", "toppra"])
def test_the_simulators_reference_is_the_exact_motion(machine, method):
    """A plan sampled every 0.05 s gives the reference the same plan sampled at the controller's
    own 5 ms gives (there the samples are the reference's knots): from the motion, not from the
    coarse samples (whose Hermite interpolant misses it by microns)."""
    coarse = plan(PlanProblem(machine, LINE, RodLimits.of(machine), sample_time=0.05), method)
    t = np.append(np.arange(0.0, coarse.duration, 0.005), coarse.duration)
    fine = JointTrajectory(t, *coarse.motion.at(t))          # samples only: no motion
    samples_only = JointTrajectory(coarse.joints.t, coarse.joints.q, coarse.joints.qd,
                                   coarse.joints.qdd, coarse.joints.qddd)
    known = make_plant(machine)[0]
    exact, wanted, rebuilt = (build_reference(machine, known, p, 0.005, 0.0)
                              for p in (coarse.joints, fine, samples_only))
    n = min(exact.t.size, wanted.t.size)
    np.testing.assert_allclose(exact.displacement[:n], wanted.displacement[:n], rtol=0, atol=1e-12)
    assert np.abs(rebuilt.displacement[:n] - wanted.displacement[:n]).max() > 1e-7
