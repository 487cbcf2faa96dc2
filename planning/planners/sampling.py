"""Helpers every time-law planner shares: sample times, rod-limit checks, and assembling results."""

from __future__ import annotations

import numpy as np

from planning.errors import InvalidProblem
from planning.kinematics.cylinders import cylinder_motion
from planning.kinematics.tip import tip_pose
from planning.machine.model import JOINTS, Machine
from planning.planners.problem import CylinderPeaks, PlanProblem, PlanResult, RodLimits
from planning.trajectory import CylinderTrajectory, JointTrajectory


def sample_count(duration: float, sample_time: float) -> int:
    """Samples from 0 to ``duration`` every ``sample_time``, the last one at the duration."""
    return int(np.ceil(duration / sample_time - 1e-9)) + 1


def sample_times(problem: PlanProblem, duration: float) -> np.ndarray:
    """(N,) times 0, Ts, 2 Ts, ..., duration (s). ``InvalidProblem`` past ``max_samples``."""
    count = sample_count(duration, problem.sample_time)
    if count > problem.max_samples:
        raise InvalidProblem(
            f"a {duration:.4f} s plan sampled every {problem.sample_time} s has {count} samples, "
            f"more than the {problem.max_samples} allowed: raise sample_time",
            field="sample_time", value=problem.sample_time,
            limit=duration / (problem.max_samples - 1))
    t = np.arange(count, dtype=float) * problem.sample_time
    t[-1] = duration
    return t


def rod_peaks(machine: Machine, q, qd, qdd) -> CylinderPeaks:
    """Peak |rod speed| and |rod acceleration| over (N, 3) joint samples."""
    _length, velocity, acceleration = cylinder_motion(machine, q, qd, qdd)
    return CylinderPeaks(np.abs(velocity).max(axis=0), np.abs(acceleration).max(axis=0))


def limit_ratio(peaks: CylinderPeaks, limits: RodLimits) -> tuple[float, str]:
    """Largest peak/limit ratio and a phrase naming the cylinder and quantity that sets it."""
    speed = peaks.speed / limits.max_speed
    acceleration = peaks.acceleration / limits.max_acceleration
    j_speed, j_acc = int(np.argmax(speed)), int(np.argmax(acceleration))
    if speed[j_speed] >= acceleration[j_acc]:
        return float(speed[j_speed]), (
            f"{JOINTS[j_speed]} rod speed {peaks.speed[j_speed]:.4f} m/s against "
            f"{limits.max_speed[j_speed]} m/s")
    return float(acceleration[j_acc]), (
        f"{JOINTS[j_acc]} rod acceleration {peaks.acceleration[j_acc]:.4f} m/s^2 against "
        f"{limits.max_acceleration[j_acc]} m/s^2")


def assemble_result(method: str, problem: PlanProblem, t, q, qd, qdd, qddd, *,
                    shortest_duration: float, peaks: CylinderPeaks,
                    diagnostics: dict | None = None) -> PlanResult:
    """A ``PlanResult`` from sampled joint motion: cylinders by the chain rule, tip by FK."""
    machine = problem.machine
    joints = JointTrajectory(t, q, qd, qdd, qddd)
    return PlanResult(method=method, joints=joints,
                      cylinders=CylinderTrajectory.from_joints(machine, joints),
                      tip=tip_pose(machine, joints.q), shortest_duration=shortest_duration,
                      peaks=peaks, limits=problem.limits, diagnostics=diagnostics or {})
