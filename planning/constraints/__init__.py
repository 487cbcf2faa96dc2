"""The limits a plan keeps, one module each, each with rows for TOPP-RA and an exact check
(``base.py`` says how): rod speed by direction, rod acceleration, pump flow (kinematic) and,
when a load is planned, cylinder force within the relief, the outlet chamber within its port
relief and valve capacity at that load.

Every planner reads its limits here: TOPP-RA takes the rows at its grid points; quintic, LSPB
and min_jerk find their shortest duration against the rows (``base.shortest_stretch``); the
dense re-checks and the summary's ratios use ``ratios``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.interpolate import CubicSpline

from planning.constraints.base import PathPoints, RodMotion, Rows, Stretch, shortest_stretch
from planning.constraints.cylinder_force import FORCE_MARGIN, CylinderForce
from planning.constraints.outlet_pressure import PRESSURE_MARGIN, OutletPressure
from planning.constraints.pump_flow import PumpFlow
from planning.constraints.rod_acceleration import RodAcceleration
from planning.constraints.rod_speed import RodSpeed
from planning.constraints.valve_capacity import VALVE_MARGIN, ValveCapacity
from planning.dynamics.load import Load
from planning.dynamics.rod_forces import PathForces, RodForceModel, circuit
from planning.kinematics.cylinders import cylinder_derivatives

__all__ = ["CylinderForce", "FORCE_MARGIN", "OutletPressure", "PRESSURE_MARGIN", "PathPoints", "PumpFlow", "RodAcceleration",
           "RodMotion", "RodSpeed", "Rows", "Stretch", "VALVE_MARGIN", "ValveCapacity",
           "dynamic_limits", "kinematic_limits", "motion_points", "path_forces", "rod_motion",
           "shortest_stretch", "worst"]


def kinematic_limits(limits) -> tuple:
    """Rod speed by direction, rod acceleration and pump flow of ``RodLimits``."""
    return (RodSpeed(limits), RodAcceleration(limits), PumpFlow(limits))


def dynamic_limits(machine, limits) -> tuple:
    """Cylinder force, outlet pressure and valve capacity of ``machine``'s circuit (with
    ``limits``' rod speeds, where the friction bound is tangent)."""
    hydraulics = circuit(machine)
    return (CylinderForce(hydraulics, limits), OutletPressure(hydraulics, limits),
            ValveCapacity(hydraulics, limits))


def rows_at(constraints, points: PathPoints) -> Rows:
    """The rows of ``constraints`` at ``points``, side by side."""
    return Rows.join([c.rows(points) for c in constraints])


FORCE_POINTS = 1001
"""Points in s at which a path's force terms are evaluated once per path and load."""


@lru_cache(maxsize=64)
def _path_forces(machine, path, load: Load) -> tuple[np.ndarray, np.ndarray]:
    s = np.linspace(0.0, 1.0, FORCE_POINTS)
    q, qs, qss, _ = path.derivatives(s, order=2)
    return s, RodForceModel.of(machine, load).path_terms(q, qs, qss).stacked()


@lru_cache(maxsize=64)
def _force_spline(machine, path, load: Load) -> CubicSpline:
    return CubicSpline(*_path_forces(machine, path, load))


def path_forces(machine, path, load: Load, s) -> PathForces:
    """The force terms of ``path`` at (M,) values of s: the cached grid's values where s is a
    sub-grid of it, else a cubic interpolation of them."""
    grid, values = _path_forces(machine, path, load)
    s = np.asarray(s, dtype=float)
    stride, rest = divmod(FORCE_POINTS - 1, max(s.size - 1, 1))
    if not rest and s.size > 1 and np.array_equal(grid[::stride], s):
        return PathForces.from_stacked(values[::stride])
    return PathForces.from_stacked(_force_spline(machine, path, load)(np.clip(s, 0.0, 1.0)))


def motion_points(machine, load: Load | None, q, qd, qdd) -> PathPoints:
    """A sampled motion as path points with (u, x) = (0, 1) (q_s = qd, q_ss = qdd: stretching
    it in time by k gives (0, 1/k^2))."""
    q, qd, qdd = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (q, qd, qdd))
    _, first, second = cylinder_derivatives(machine, q)
    forces = None if load is None else RodForceModel.of(machine, load).path_terms(q, qd, qdd)
    return PathPoints(first * qd, second * qd**2 + first * qdd, forces)


def rod_motion(machine, load: Load | None, q, qd, qdd, tip=None) -> RodMotion:
    """Rod velocity, acceleration and (with a load) the required force of a sampled motion."""
    _, first, second = cylinder_derivatives(machine, q)
    force = (None if load is None
             else RodForceModel.of(machine, load).required(q, qd, qdd, lever=first))
    return RodMotion(first * qd, second * qd**2 + first * qdd, force, tip)


def worst(constraints, motion: RodMotion) -> tuple[float, str]:
    """The largest value-over-limit of ``constraints`` on ``motion`` and a phrase naming it. A
    force beyond its limit is named before the valve capacity it exhausts (against a force
    beyond the supply the open valve passes nothing, an infinite ratio that says less)."""
    found = []
    for constraint in constraints:
        ratios = constraint.ratios(motion)
        if ratios.size == 0:
            continue
        index = int(np.argmax(ratios))
        sample, column = np.unravel_index(index, ratios.shape)
        found.append((float(ratios.flat[index]), constraint, int(sample), int(column)))
    if not found:
        return -np.inf, ""
    forces = [item for item in found if isinstance(item[1], (CylinderForce, OutletPressure))
              and item[0] > 1.0]
    ratio, constraint, sample, column = max(forces or found, key=lambda item: item[0])
    return ratio, constraint.describe(motion, sample, column)


def planned_limits(problem) -> tuple:
    """Every limit a problem's plan keeps: the kinematic ones, and the dynamic ones when it
    plans a load with ``dynamic_limits`` on."""
    kinematic = kinematic_limits(problem.limits)
    return kinematic + load_limits(problem)


def load_limits(problem) -> tuple:
    """The dynamic limits a problem plans (none without a load or with them off)."""
    if getattr(problem, "load", None) is None or not problem.dynamic_limits:
        return ()
    return dynamic_limits(problem.machine, problem.limits)


@dataclass(frozen=True)
class ForcePeaks:
    """Per cylinder, (3,) each: the largest |required force| (N), the forces available (relief x
    piston area extending, x annulus area retracting, N), the largest required over available in
    the direction it acts (-), the largest rod speed over the open valve's speed at that load
    (-) and over the speed at which the outlet chamber reaches its planned limit
    (``PRESSURE_MARGIN`` x the port relief, -)."""

    peak_force: np.ndarray
    max_extend_force: np.ndarray
    max_retract_force: np.ndarray
    peak_force_ratio: np.ndarray
    peak_valve_ratio: np.ndarray
    peak_outlet_ratio: np.ndarray

    @classmethod
    def of(cls, machine, motion: RodMotion) -> "ForcePeaks":
        hydraulics = circuit(machine)
        force = motion.force
        ratio = CylinderForce(hydraulics, None, margin=1.0).ratios(motion)
        valve = ValveCapacity(hydraulics, None, margin=1.0).ratios(motion)
        outlet = OutletPressure(hydraulics, None).ratios(motion)
        return cls(np.abs(force).max(axis=0), hydraulics.extend_force,
                   hydraulics.retract_force, ratio.max(axis=0), valve.max(axis=0),
                   outlet.max(axis=0))

    @staticmethod
    def worst(peaks: list["ForcePeaks"]) -> "ForcePeaks":
        first = peaks[0]
        return ForcePeaks(np.max([p.peak_force for p in peaks], axis=0), first.max_extend_force,
                          first.max_retract_force,
                          np.max([p.peak_force_ratio for p in peaks], axis=0),
                          np.max([p.peak_valve_ratio for p in peaks], axis=0),
                          np.max([p.peak_outlet_ratio for p in peaks], axis=0))
