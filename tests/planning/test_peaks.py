"""The exact peak search (``planning.planners.peaks``) against dense evaluation: a maximum just
before or just after a knot, where the bracket's cubic is a poor model (FINDINGS F23: a smooth
interior maximum 0.45 ms before a jerk-limited knot was reported 1e-7 relative low), and TOPP-RA's
binding peaks, which sit at or next to its grid points."""

import numpy as np
import pytest

from planning.planners import plan
from planning.planners.peaks import peaks_of, rod_coefficients, rod_signals
from planning.planners.problem import CartesianPath, PlanProblem, RodLimits
from planning.paths.tip_paths import SplinePath
from tests.planning.test_time_optimal_oracle import random_tip_walk

K = 2.5


def _waves(r):
    """Two signals (values, slopes along r): cos(K (r - r0)) with its maximum 1 at r0 = 1 - 4.5e-4,
    just before the knot at 1, and at r1 = 1 + 3e-4, just after it."""
    r = np.asarray(r, dtype=float)
    phase = K * (r[:, None] - np.array([1.0 - 4.5e-4, 1.0 + 3e-4]))
    return np.cos(phase), -K * np.sin(phase)


@pytest.mark.parametrize("points", [3, 4, 9])
def test_a_maximum_next_to_a_knot_is_found_to_the_last_bits(points):
    found = peaks_of(_waves, [0.0, 1.0, 2.0], points)
    dense = np.linspace(0.99, 1.01, 2_000_001)
    values = _waves(dense)[0]
    assert np.all(found.value >= values.max(axis=0) - 1e-15)   # the dense grid's, to 1e-15
    assert found.value == pytest.approx([1.0, 1.0], abs=1e-15)  # the maxima, to the last bits
    assert found.at == pytest.approx([1.0 - 4.5e-4, 1.0 + 3e-4], abs=1e-7)
    # per piece: each maximum in its own piece, and the other piece's side of the knot
    assert found.per_piece[0, 0] == pytest.approx(1.0, abs=1e-15)
    assert found.per_piece[1, 1] == pytest.approx(1.0, abs=1e-15)


def test_a_floor_refines_a_maximum_below_the_largest_grid_value():
    """A maximum of the second piece under the first piece's larger value is refined when a
    floor under it is asked for (to find every place over a limit)."""
    def evaluate(r):
        values, slopes = _waves(r)
        lower = np.where(r[:, None] > 1.0, 0.9, 1.0)
        return values * lower, slopes * lower
    found = peaks_of(evaluate, [0.0, 1.0, 2.0], 3, floor=[0.5, 0.5])
    assert found.per_piece[1, 1] == pytest.approx(0.9, abs=1e-15)


def test_toppras_summary_is_at_or_above_its_motion_next_to_every_grid_point(machine):
    """TOPP-RA's constant s'' per grid interval puts its binding rod accelerations at or next to
    its grid points: the summary's peaks against the motion returned evaluated densely (the
    rod signals from the linkage's jets of ``result.motion``) within a thousandth of every
    interval of each grid point, on a tip spline through 12 waypoints."""
    path = CartesianPath((SplinePath(random_tip_walk(machine, 12, 1), machine.segment_lengths[2]),))
    problem = PlanProblem(machine, path, RodLimits.of(machine, max_pump_flow=1.5e-3))
    result = plan(problem, "toppra")
    (knots,) = result.motion.knots
    knots = np.asarray(knots)          # s from the start (one segment)
    near = np.concatenate([knots[1:-1, None] + np.diff(knots).min() * 1e-3 * side
                           * np.linspace(1e-6, 1.0, 41) for side in (-1.0, 1.0)]).ravel()
    t = np.sort(np.concatenate([near, np.linspace(0.0, result.duration, 200_001)]))
    signals = np.concatenate([rod_signals(machine, *rod_coefficients(
        machine, *result.motion.at(chunk)))[0] for chunk in np.array_split(t, 20)])
    extend, retract = signals[:, 0:3].max(axis=0), signals[:, 3:6].max(axis=0)
    acceleration = np.maximum(signals[:, 6:9], signals[:, 9:12]).max(axis=0)
    flow = signals[:, 12:].max()
    peaks, limits = result.peaks, problem.limits
    for summary, dense, limit in ((peaks.extend_speed, extend, limits.max_extend_speed),
                                  (peaks.retract_speed, retract, limits.max_retract_speed),
                                  (peaks.acceleration, acceleration, limits.max_acceleration),
                                  (peaks.pump_flow, flow, limits.max_pump_flow)):
        assert np.all(np.asarray(summary) >= np.asarray(dense) * (1 - 1e-12))
        assert np.all(np.asarray(summary) <= np.asarray(dense) * (1 + 1e-6))   # found, not guessed
        assert np.all(np.asarray(summary) <= np.asarray(limit) * (1 + 1e-9))
    # a binding acceleration among them, as the case is meant to have
    assert np.max(peaks.acceleration / limits.max_acceleration) > 1 - 1e-3
