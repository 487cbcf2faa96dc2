"""One check every plan must pass, whatever planner made it."""

from __future__ import annotations

import dataclasses

import numpy as np

from planning.planners.sampling import LAST_INTERVAL_FLOOR, limit_ratio, rod_peaks, sample_times
from planning.trajectory import CylinderTrajectory, JointTrajectory
from tests import oracles


def _agrees(derivative, samples, t, keep, relative=2e-3):
    """Sampled derivative against a second-order finite difference of the samples."""
    numeric = np.gradient(samples, t, axis=0, edge_order=2)
    scale = np.abs(derivative).max() + 1e-12
    error = np.abs(numeric - derivative)[keep].max()
    assert error <= relative * scale, (error, scale)
    return True


def _assert_derivatives(problem, result) -> bool:
    """Sampled derivatives against finite differences of the samples, away from the ends and
    from the instants where a time law's acceleration jumps (switches) or a segment ends (where
    jerk may jump); False when no sample lies that far from them."""
    joints, cylinders, t = result.joints, result.cylinders, result.joints.t
    switches = list(result.diagnostics.switch_times or ())
    ends = list(np.cumsum(result.diagnostics.segment_durations))
    keep = np.ones(t.size, dtype=bool)
    keep[[0, -1]] = False
    for instant in switches + ends:
        keep &= np.abs(t - instant) > 1.5 * problem.sample_time
    if not keep.any():
        return False
    pairs = [(joints.qd, joints.q), (joints.qdd, joints.qd),
             (cylinders.velocity, cylinders.length), (cylinders.acceleration, cylinders.velocity)]
    if not switches:
        pairs.append((joints.qddd, joints.qdd))
    for derivative, samples in pairs:
        assert _agrees(derivative, samples, t, keep)
    return True


def assert_valid_plan(problem, result, method, dense_factor=20):
    assert result.method == method
    machine, joints, cylinders = problem.machine, result.joints, result.cylinders
    t = joints.t
    # sampling: from 0 to the duration, every sample_time
    assert t[0] == 0.0 and np.isclose(t[-1], result.duration)
    assert np.allclose(np.diff(t)[:-1], problem.sample_time)
    assert (min(LAST_INTERVAL_FLOOR, t[-1]) <= t[-1] - t[-2]
            <= problem.sample_time * (1 + 1e-9) + LAST_INTERVAL_FLOOR)
    # derivatives are derivatives (on the samples, and on the dense re-plan below, whose samples
    # also fall between a TOPP-RA law's switches, often closer than the sample time)
    checked = _assert_derivatives(problem, result)
    # cylinders and tip are what independent geometry says of the joints
    assert np.abs(cylinders.length - oracles.cylinder_lengths(machine, joints.q)).max() < 1e-9
    assert np.allclose(cylinders.displacement, cylinders.length - machine.min_lengths)
    assert np.abs(result.tip[:, :2] - oracles.world_pins(machine, joints.q)["tip"]).max() < 1e-9
    # ranges and strokes
    assert np.all(joints.q >= machine.joint_limits[:, 0] - 1e-12)
    assert np.all(joints.q <= machine.joint_limits[:, 1] + 1e-12)
    # the samples are the plan's motion at the sample times
    for sampled, exact in zip((joints.q, joints.qd, joints.qdd, joints.qddd), result.motion.at(t)):
        assert np.array_equal(sampled, exact)
    # rod limits on the motion returned, on a grid much denser than the samples
    dense_problem = dataclasses.replace(problem, duration=result.duration,
                                        sample_time=problem.sample_time / dense_factor,
                                        max_samples=10**7)
    dense_joints = JointTrajectory.of(result.motion, sample_times(dense_problem, result.duration))
    dense = dataclasses.replace(result, joints=dense_joints,
                                cylinders=CylinderTrajectory.from_joints(machine, dense_joints))
    assert _assert_derivatives(dense_problem, dense) or checked, "no sample away from switches"
    peaks = rod_peaks(machine, dense.joints.q, dense.joints.qd, dense.joints.qdd)
    assert np.all(peaks.speed <= problem.limits.max_speed * (1 + 1e-9)), peaks.speed
    assert np.all(peaks.acceleration <= problem.limits.max_acceleration * (1 + 1e-9))
    ratio, reason = limit_ratio(peaks, problem.limits)     # direction limits and pump flow too
    assert ratio <= 1 + 1e-9, reason
    # the reported peaks are the real ones: below what the dense grid finds by no more than a grid
    # misses on a smooth peak, above it only by what a grid can miss next to an acceleration jump
    for reported, found in ((result.peaks.speed, peaks.speed),
                            (result.peaks.acceleration, peaks.acceleration)):
        assert np.all(found <= reported * (1 + 1e-5) + 1e-12)
        assert np.all(reported <= found * (1 + 1e-2) + 1e-12)
    return peaks
