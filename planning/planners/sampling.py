"""Helpers every time-law planner shares: sample times, rod-limit checks, and assembling results."""

from __future__ import annotations

import math

import numpy as np

from planning.constraints import kinematic_limits
from planning.errors import Infeasible, InvalidProblem
from planning.kinematics.cylinders import cylinder_motion
from planning.kinematics.tip import tip_pose
from planning.machine.model import Machine
from planning.planners.diagnostics import PlanDiagnostics
from planning.planners.problem import (MAX_DURATION, CylinderPeaks, PlanProblem, PlanResult,
                                       RodLimits)
from planning.trajectory import CylinderTrajectory, JointTrajectory


LAST_INTERVAL_FLOOR = 2e-9
"""s: a last sample interval shorter than this is merged into the one before it (the sample it
would start at is dropped; the last interval is then up to ``sample_time`` plus this, plus
1e-9 of ``sample_time``): the JointTrajectory answer counts time in whole nanoseconds, and two
samples closer than that would share their ``time_from_start``, which ROS trajectory
controllers refuse."""


def sample_count(duration: float, sample_time: float) -> int:
    """Samples from 0 to ``duration`` every ``sample_time``, the last one at the duration (at
    least two; see ``LAST_INTERVAL_FLOOR``)."""
    return max(int(np.ceil((duration - LAST_INTERVAL_FLOOR) / sample_time - 1e-9)) + 1, 2)


def sample_times(problem: PlanProblem, duration: float) -> np.ndarray:
    """(N,) times 0, Ts, 2 Ts, ..., duration (s). ``InvalidProblem`` past ``max_samples``,
    ``Infeasible`` for a duration longer than ``MAX_DURATION``."""
    if not math.isfinite(duration) or duration > MAX_DURATION:
        raise Infeasible(f"the plan would last {duration:.4g} s, longer than the "
                         f"{MAX_DURATION:.0f} s a plan may: the limits are too tight for this "
                         "path", field="limits", value=duration, limit=MAX_DURATION)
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
    """Peak rod speeds (both ways), accelerations and pump flow over (N, 3) joint samples."""
    _length, velocity, acceleration = cylinder_motion(machine, q, qd, qdd)
    return rate_peaks(machine, velocity, acceleration)


def rate_peaks(machine: Machine, velocity, acceleration) -> CylinderPeaks:
    """The same peaks from (N, 3) rod velocities (m/s) and accelerations (m/s^2)."""
    extend, retract = np.maximum(velocity, 0.0), np.maximum(-velocity, 0.0)
    pistons = np.array([c.piston_area for c in machine.cylinders])
    annuli = np.array([c.annulus_area for c in machine.cylinders])
    flow = extend @ pistons + retract @ annuli
    return CylinderPeaks(column_max(np.abs(velocity)), column_max(np.abs(acceleration)),
                         column_max(extend), column_max(retract), float(flow.max()))


def column_max(values) -> np.ndarray:
    """``values.max(axis=0)`` for (N, 3) arrays, the same numbers: numpy reduces a C-ordered
    array's three columns several times slower than it copies it to column order and reduces
    that."""
    return np.asfortranarray(values).max(axis=0)


def worst_peak(constraints, peaks: CylinderPeaks, order: int) -> tuple[float, str]:
    """The largest peak/limit ratio of ``constraints`` (``planning.constraints``) that scale as
    1 / T^``order`` under a stretch to T, and the phrase naming it (the first of equals)."""
    ratios = [(ratio, constraint, index) for constraint in constraints
              if constraint.order == order
              for index, ratio in enumerate(constraint.peak_ratios(peaks).tolist())]
    ratio, constraint, index = max(ratios, key=lambda item: item[0])
    return float(ratio), constraint.describe_peak(peaks, index)


def rate_ratios(peaks: CylinderPeaks, limits: RodLimits) -> tuple[float, float, str, str]:
    """(largest rate ratio, largest acceleration ratio, the phrases naming each).

    Rate ratios (speeds and pump flow, which scale as 1/T when a plan is stretched to duration T)
    and acceleration ratios (1/T^2) are kept apart so that a shortest duration follows from them.
    """
    constraints = kinematic_limits(limits)
    rate, rate_reason = worst_peak(constraints, peaks, 1)
    acceleration, acceleration_reason = worst_peak(constraints, peaks, 2)
    return rate, acceleration, rate_reason, acceleration_reason


def limit_ratio(peaks: CylinderPeaks, limits: RodLimits) -> tuple[float, str]:
    """Largest peak/limit ratio and a phrase naming the cylinder and quantity that sets it."""
    rate, acceleration, rate_reason, acceleration_reason = rate_ratios(peaks, limits)
    return (rate, rate_reason) if rate >= acceleration else (acceleration, acceleration_reason)


def shortest_by_scaling(peaks_at_one_second: CylinderPeaks, limits: RodLimits,
                        margin: float) -> float:
    """The shortest duration (s) of a rest-to-rest plan whose peaks when it lasts 1 s are given:
    rates scale as 1/T and accelerations as 1/T^2, so T = max(rate ratio, sqrt(acc. ratio))."""
    ratios = {1: [], 2: []}         # worst_peak's numbers, without its phrases
    for constraint in kinematic_limits(limits):
        ratios[constraint.order] += constraint.peak_ratios(peaks_at_one_second).tolist()
    return max(max(ratios[1]), math.sqrt(max(ratios[2]))) * (1.0 + margin)


def assemble_result(method: str, problem: PlanProblem, joints: JointTrajectory, *,
                    shortest_duration: float, peaks: CylinderPeaks,
                    diagnostics: PlanDiagnostics | None = None, tip=None,
                    cylinders: CylinderTrajectory | None = None,
                    force_peaks=None, forces=None, sides=None) -> PlanResult:
    """A ``PlanResult`` from the plan's motion sampled (``JointTrajectory.of``): cylinders by
    the chain rule, tip by FK
    (``tip``, ``cylinders``: the caller's ``tip_pose(machine, q)`` and cylinder motion when it
    already has them). With a load, the required rod forces at the samples (``forces``: the
    caller's, else from the joint motion), and their peaks: the motion's own, refined around the
    samples' local maxima (``ForcePeaks.of_motion``; ``sides``: the caller's rod motion at its
    ``side_times``, if it has it), and the caller's ``force_peaks`` from a denser grid where
    they are higher."""
    from planning.constraints import ForcePeaks, RodMotion, rod_motion

    machine = problem.machine
    if joints.motion is None:
        raise ValueError("a plan's joints must carry the motion they sample")
    if cylinders is None:
        cylinders = CylinderTrajectory.from_joints(machine, joints)
    if problem.load is None:
        forces = None
    else:
        if forces is None:
            sampled = rod_motion(machine, problem.load, joints.q, joints.qd, joints.qdd)
            forces = sampled.force
        else:       # the rods' motion is the cylinders' (the same chain rule)
            sampled = RodMotion(cylinders.velocity, cylinders.acceleration, forces)
        # the motion's own peaks, refined around the samples' maxima: never below a sample
        refined = ForcePeaks.of_motion(machine, problem.load, joints.motion, joints.t, sampled,
                                       sides)
        force_peaks = refined if force_peaks is None else ForcePeaks.worst([force_peaks,
                                                                            refined])
    return PlanResult(method=method, joints=joints, cylinders=cylinders,
                      tip=tip_pose(machine, joints.q) if tip is None else tip,
                      shortest_duration=shortest_duration,
                      peaks=peaks, limits=problem.limits,
                      diagnostics=diagnostics or PlanDiagnostics(),
                      forces=forces, force_peaks=force_peaks)
