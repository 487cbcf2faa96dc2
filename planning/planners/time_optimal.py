"""Time-optimal motion along a path under the cylinder limits: TOPP-RA (the ``toppra`` library).

The geometric path q(s), s in [0, 1], is exact: the inverse kinematics of a Cartesian path (with
exact derivatives), the straight line between two joint waypoints, or a C4 spline through more.
The constraints are the rows of ``planning.constraints`` in (u, x) = (s'', s'^2) at every grid
point (rod speed by direction, rod acceleration, pump flow; with a load, cylinder force and valve
capacity), given to toppra as one linear constraint,
discretised by interpolation (enforced at both ends of every interval). Between grid points
toppra's answer can still exceed a limit slightly (toppra issues #41, #56, #150); ours cannot: the
time law, constant s'' on each interval, is checked on a dense grid (both sides of every grid
point) and, if needed, stretched uniformly in time by the exact factor that brings every peak
within its limit.
"""

from __future__ import annotations

import time
from functools import lru_cache

import numpy as np

from planning.constraints import PathPoints, path_forces, planned_limits, rows_at
from planning.errors import InvalidProblem, SolverFailed
from planning.paths.joint_paths import (JointSplinePath, StraightJointPath,
                                        checked_tip_following_path)
from planning.planners.load_limits import check_feasible_at_some_speed
from planning.planners.path_following import (COEFFICIENT_POINTS, MARGIN, Segment, path_coefficients, plan_segments,
                                              unit_peaks)
from planning.planners.problem import JointPath, PlanProblem, PlanResult
from planning.interpolation.time_laws import QuinticLaw
from planning.planners.lspb import fastest_trapezoid
from planning.planners.quintic import validate_joint_waypoints
from planning.planners.sampling import shortest_by_scaling

NAME = "toppra"
GRID_POINTS = 201
"""toppra grid points along s."""


def _toppra_path(path):
    """Our path as a toppra geometric path (``__call__(s, order)``, ``dof``, ``path_interval``)."""
    from toppra.interpolator import AbstractGeometricPath

    class ToppraPath(AbstractGeometricPath):
        def __call__(self, path_positions, order=0):
            s = np.atleast_1d(np.asarray(path_positions, dtype=float))
            values = path.derivatives(s)[order]
            return values if np.ndim(path_positions) else values[0]

        @property
        def dof(self):
            return 3

        @property
        def path_interval(self):
            return np.array([0.0, 1.0])

    return ToppraPath()


def _seam_constraint(problem: PlanProblem, path):
    """Every limit of ``planning.constraints`` as one toppra ``LinearConstraint``: rows on x
    alone (rod speeds, pump flow) as toppra's x bounds, the rest (rod acceleration, and with a
    load cylinder force and valve capacity) as ``a u + b x - bound <= 0``."""
    from toppra.constraint import DiscretizationType, LinearConstraint

    constraints = planned_limits(problem)

    class SeamConstraint(LinearConstraint):
        def __init__(self):
            super().__init__()
            self.discretization_type = DiscretizationType.Interpolation
            self.identical = True

        def compute_constraint_params(self, _path, gridpoints, *args, **kwargs):
            grid = path_coefficients(problem, path, len(gridpoints))
            if np.array_equal(grid.s, gridpoints):     # toppra's grid: the values themselves
                c1, c2 = grid.velocity, grid.curvature
            else:
                c1, c2 = path_coefficients(problem, path).at(gridpoints)
            forces = (path_forces(problem.machine, path, problem.load, gridpoints)
                      if len(constraints) > 3 else None)
            rows = rows_at(constraints, PathPoints(c1, c2, forces))
            on_x = np.all(rows.a == 0, axis=0) & np.all(rows.b >= 0, axis=0)
            with np.errstate(divide="ignore", invalid="ignore"):
                x_max = np.min(np.where(rows.b[:, on_x] > 0, rows.bound[:, on_x]
                                        / rows.b[:, on_x], np.inf), axis=1, initial=np.inf)
            x_bound = np.column_stack([np.zeros_like(x_max), np.minimum(x_max, 1e12)])
            a, b, bound = rows.a[:, ~on_x], rows.b[:, ~on_x], rows.bound[:, ~on_x]
            m = a.shape[1]
            return a, b, -bound, np.eye(m), np.zeros(m), None, x_bound

    return SeamConstraint()


class ConstantAccelerationLaw:
    """s(t) with constant s'' on each grid interval, from toppra's s' at the grid points,
    normalised to last 1 s like the other time laws (``planning.interpolation.time_laws``)."""

    def __init__(self, grid: np.ndarray, rates: np.ndarray) -> None:
        ds = np.diff(grid)
        starts = np.concatenate([[0.0], np.cumsum(2.0 * ds / (rates[:-1] + rates[1:]))])
        self.duration = float(starts[-1])     # s, as toppra planned it
        self.grid = grid
        self.rates = rates * self.duration    # per unit normalised time
        self.accelerations = (self.rates[1:] ** 2 - self.rates[:-1] ** 2) / (2.0 * ds)
        self.starts = starts / self.duration

    @property
    def switch_times(self) -> np.ndarray:
        """Normalised times where s'' jumps: the inner grid points."""
        return self.starts[1:-1]

    def unit(self, tau):
        """(s, ds, d2s, d3s) with respect to normalised time tau in [0, 1]."""
        tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
        i = np.clip(np.searchsorted(self.starts, tau, side="right") - 1, 0, self.grid.size - 2)
        dt = tau - self.starts[i]
        u = self.accelerations[i]
        s = np.minimum(self.grid[i] + self.rates[i] * dt + 0.5 * u * dt * dt, 1.0)
        return s, self.rates[i] + u * dt, u, np.zeros_like(s)


def _paths(problem: PlanProblem):
    if isinstance(problem.path, JointPath):
        validate_joint_waypoints(problem)
        waypoints = problem.path.waypoints
        if len(waypoints) == 2:
            return [(StraightJointPath(waypoints[0], waypoints[1]), None)]
        return [(JointSplinePath(waypoints), None)]
    result = []
    for tip_path in problem.path.segments:
        path = checked_tip_following_path(problem.machine, tip_path)
        result.append((path, tip_path))
    return result


def _solve(problem: PlanProblem, path) -> tuple[ConstantAccelerationLaw, dict]:
    """toppra's time law along one segment, and what it reports."""
    import toppra

    started = time.perf_counter()
    grid = np.linspace(0.0, 1.0, GRID_POINTS)
    solver = toppra.algorithm.TOPPRA([_seam_constraint(problem, path)], _toppra_path(path),
                                     gridpoints=grid, solver_wrapper="seidel")
    solver.compute_parameterization(0.0, 0.0)
    data = solver.problem_data
    if data.return_code != toppra.algorithm.ParameterizationReturnCode.Ok or data.sd_vec is None:
        raise SolverFailed(f"toppra found no parameterisation ({data.return_code})", field="path")
    rates = np.maximum(np.asarray(data.sd_vec, dtype=float), 0.0)
    if not np.all(rates[:-1] + rates[1:] > 0):
        raise SolverFailed("toppra's answer stops on the path: a limit allows no motion there",
                           field="path")
    law = ConstantAccelerationLaw(grid, rates)
    return law, {"toppra_duration": law.duration, "grid_points": GRID_POINTS,
                 "solve_time": time.perf_counter() - started}


@lru_cache(maxsize=64)
def _quintic_unit_peaks(machine, path):
    """The quintic's rod peaks at 1 s along ``path``: geometry only, so kept per path object."""
    return unit_peaks(PlanProblem(machine, None, None), path, QuinticLaw())


class _LimitsKey:
    """``RodLimits`` (numpy arrays, so unhashable) as a cache key: equal when every limit is."""

    __slots__ = ("limits", "_key")

    def __init__(self, limits) -> None:
        self.limits = limits
        self._key = tuple(np.asarray(getattr(limits, name), dtype=float).tobytes()
                          for name in ("max_speed", "max_acceleration", "max_extend_speed",
                                       "max_retract_speed", "piston_area", "annulus_area")
                          ) + (limits.max_pump_flow,)

    def __hash__(self) -> int:
        return hash(self._key)

    def __eq__(self, other) -> bool:
        return isinstance(other, _LimitsKey) and self._key == other._key


@lru_cache(maxsize=64)
def _lspb_shortest(machine, path, limits: _LimitsKey) -> float:
    """LSPB's shortest duration along ``path`` under ``limits``: kept per path object and limits
    (a repeated request finds it), like the quintic's peaks."""
    return fastest_trapezoid(PlanProblem(machine, None, limits.limits), path)[1]


def plan(problem: PlanProblem) -> PlanResult:
    """The time-optimal plan along ``problem.path`` (rest to rest) under the rod limits.

    toppra gives the shape of the time law; its duration is then set exactly from the law's
    dense peaks (rates ~ 1/T, accelerations ~ 1/T^2), which is toppra's own duration when its
    answer holds between grid points and a slightly longer one when it does not. The diagnostics
    give the quintic's and LSPB's shortest durations on the same path and how much shorter this
    plan is.
    """
    if not problem.boundary.at_rest:
        raise InvalidProblem("toppra plans are rest to rest: boundary velocities and "
                             "accelerations must be zero", field="start_velocity")
    segments, reports = [], []
    for path, tip_path in _paths(problem):
        try:
            law, report = _solve(problem, path)
        except SolverFailed:
            # no motion at all where gravity and soil alone break a limit: say where and why
            check_feasible_at_some_speed(problem, path, path_coefficients(problem, path),
                                         np.linspace(0.0, 1.0, COEFFICIENT_POINTS), tip_path)
            raise
        peaks = unit_peaks(problem, path, law)
        shortest = shortest_by_scaling(peaks, problem.limits, MARGIN)
        report["retimed_by"] = shortest / law.duration
        segments.append(Segment(path, law, shortest, peaks, tip_path))
        reports.append(report)
    baselines = {
        "quintic": sum(shortest_by_scaling(_quintic_unit_peaks(problem.machine, seg.path),
                                           problem.limits, MARGIN) for seg in segments),
        "lspb": sum(_lspb_shortest(problem.machine, seg.path, _LimitsKey(problem.limits))
                    for seg in segments),
    }
    total = sum(seg.shortest for seg in segments)
    comparison = {f"{name}_duration": value for name, value in baselines.items()}
    comparison.update({f"shorter_than_{name}": 1.0 - total / value
                       for name, value in baselines.items()})
    return plan_segments(problem, NAME, segments, {"toppra": reports,
                                                    "same_path": comparison})
