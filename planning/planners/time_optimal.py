"""Time-optimal motion along a path under the cylinder limits: TOPP-RA.

The geometric path q(s), s in [0, 1], is exact: the inverse kinematics of a Cartesian path (with
exact derivatives), the straight line between two joint waypoints, or a C4 spline through more.
Every limit of ``planning.constraints`` gives linear rows ``a u + b x <= bound`` in
(u, x) = (s'', s'^2) at each grid point (rod acceleration, rod speed by direction, pump flow;
with a planned load cylinder force, outlet pressure and valve capacity), held at the start, the
middle and the end of every grid interval (``interval_rows``). TOPP-RA's two passes are compiled
(``controllable_sets``, ``forward_pass``; the ``toppra`` library's sets are their test
reference, ``toppra_library``). Between grid points the law, constant s'' per interval, is
searched exactly for its peaks; where one exceeds a limit the grid is refined there, where the
constant s'' costs time it is cut (``_gain_cuts``), and the problem solved again (``_solve``),
never stretched uniformly.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from planning.constraints import (PathPoints, load_limits, path_forces, planned_limits,
                                  rows_at, stretch_needs)
from planning.dynamics.rod_forces import PathForces
from planning.errors import Infeasible, InvalidProblem, SolverFailed
from planning.paths.joint_paths import checked_joint_path, checked_tip_following_path
from planning.paths.prepared import derived
from planning.planners.boundary import START_HOLD, forwards_from_rest, path_rates, rate_along
from planning.planners.diagnostics import PlanDiagnostics, ToppraReport
from planning.planners.controllable_sets import controllable_sets
from planning.planners.forward_pass import greedy_steps
from planning.planners.interval_gains import relative_gains
from planning.planners.load_limits import (EXACT_MARGIN, STRETCH_BAND,
                                           check_feasible_at_some_speed, dense_load_check,
                                           law_ratio, own_speed_rounds)
from planning.planners.path_following import (COEFFICIENT_POINTS, MARGIN, Segment,
                                              SegmentMotion, dense_times, full_coefficients,
                                              path_coefficients, plan_segments)
from planning.planners.peaks import (cylinder_peaks, motion_peaks, rod_coefficients, rod_motion,
                                     rod_signals)
from planning.planners.problem import JointPath, PlanProblem, PlanResult
from planning.planners.quintic import validate_joint_waypoints
from planning.planners.sampling import shortest_by_scaling
from planning.trajectory import PlanMotion

NAME = "toppra"
GRID_POINTS = 201
"""toppra grid points along s, at least."""
GRID_POINTS_PER_INTERVAL = 32
"""toppra grid points per smooth interval of the path (a spline's waypoint interval), at least,
on the first grid; then the grid follows where the law's constant s'' costs time
(``_gain_cuts``). On random joint walks of 12-100 waypoints 8 per interval were 0.66-0.81 %
above the phase-plane optimum (FINDINGS F13), 32 0.35-0.39 %, and up to 0.85 % on tip splines
through 12-30 waypoints; with the cuts within 0.27 % (``benchmarks.toppra_optimality``). Fewer
first (16) gave more overshoots to refine on long walks, which cost more than they saved."""
TOPPRA_MARGIN = 1e-4
"""Relative margin toppra's rows keep below every limit, for what happens between the three
points of each interval where they are held (it costs at most about 1e-4 of the duration)."""
END_GRADING = 0.9
"""Grid spacing at the path's ends, where the motion starts or stops and a small error in s'
costs most time, is (1 - END_GRADING) of the mean; (1 + END_GRADING) in the middle."""
REFINEMENTS = 4
"""Rounds of local grid refinement where the exact peak search finds an overshoot."""
GAIN_TOLERANCE = 1.5e-3
"""Relative gain in s'^2 over a grid interval that following the rows' bound on s'' along it
would give, above which the interval is cut (``_gain_cuts``): the time lost by the law's
constant s'' per interval, where an acceleration limit binds, grows with the intervals' length
and how fast the bound varies along them (a tip spline through many waypoints near the range's
bends), which no fixed grid follows."""
GAIN_CUTS = 16
"""Pieces an interval is cut into at most in one round (``_gain_cuts``)."""
GAIN_FLOOR = 5e-4
"""Least estimated gain (relative to the duration) worth a solve of a finer grid."""
GAIN_ROUNDS = 1
"""Rounds of cutting where the law's constant s'' costs time (``_gain_cuts``)."""
TIGHTENINGS = 3
"""Rounds in which a law from a moving state, which cannot be stretched, has its rows held
tighter where a dynamic limit is crossed between its grid points (``_solve``)."""
TIGHTENING_BAND = 1e-6
"""Intervals whose dense check asks for more than (1 - this) of the law's duration are held
tighter: those on a dynamic limit at their grid points, where it can be crossed between them."""
OWN_TIGHTENING = 1e-4
"""Relative tightening of every row of a law solved with its dynamic rows at an earlier law's
own rod speeds, friction credited (``_own_speed_solve``): that model is exact at the earlier
law only, and a law stretched does not come back within an outlet chamber's limit it crosses
(slower lowering raises its pressure), so it is held a little inside."""
MOVING_TIGHTENING = 2e-5
"""Relative tightening of the rows of a law from a moving state from its first solve, but for
its first point: between its grid points a law on a dynamic limit crosses it by up to about 1e-5
(relative, the row's; 5e-6 of the duration on paper-levelling's replans), which a second solve
held tighter where it does would cost twice the time of a replan."""
TIGHTENING_FLOOR = 1e-9
"""Relative room a tightened law leaves below a dynamic limit between its points: the plan's
check accepts a stretch of MARGIN (1e-9) over it, the least one the rows can be asked for."""
DYNAMIC_REFINE_ABOVE = 1e-3
"""Relative excess of the duration a dynamic limit asks for on the dense check over the law's,
above which the grid is refined there (a narrow notch in the outlet chamber's limit was crossed
between the rows' points by 7 % of the duration; one round clears it). Below it the plan's
uniform stretch costs less than a solve: the residual at a notch stays about 1e-4 however fine
the grid, as the law presses into it."""



def seam_rows(problem: PlanProblem, path, s, c1, c2, own=None) -> tuple[np.ndarray, ...]:
    """Every limit of ``planning.constraints`` (rod speed by direction, rod acceleration, pump
    flow; with a load, cylinder force and valve capacity) as rows ``a u + b x <= bound`` in
    (u, x) = (s'', s'^2) at (M,) points ``s`` with rod coefficients c1, c2 (M, 3): (M, R) each;
    ``own``: a law whose rod speeds the dynamic rows' tangents are taken at (``own_rate``,
    ``PathPoints.own_speed``)."""
    constraints = planned_limits(problem)
    forces = (path_forces(problem.machine, path, problem.load, s)
              if len(constraints) > 3 else None)
    speed = None if own is None or forces is None else np.abs(c1) * own_rate(own, s)[:, None]
    rows = rows_at(constraints, PathPoints(c1, c2, forces, own_speed=speed,
                                           friction_credit=speed is not None))
    return rows.a, rows.b, rows.bound


def own_rate(law, s) -> np.ndarray:
    """The path rate s' (1/s) of a ``ConstantAccelerationLaw`` at its own duration at (M,)
    points ``s``: s'^2 is linear in s on each of its grid intervals."""
    rates = law.rates / law.duration
    return np.sqrt(np.maximum(np.interp(s, law.grid, rates * rates), 0.0))


def interval_rows(grid, rows_at_points, rows_at_middles, tighter=None, bounds=None):
    """Rows in (u_i, x_i) of every grid interval [s_i, s_i+1] held at its start, its middle and
    its end, and the bound on x at each grid point: (a, b, c) (N, R) and x_max (N,).

    Along an interval u is constant and x(s) = x_i + 2 (s - s_i) u, so a row a u + b x <= c at s
    becomes (a + 2 (s - s_i) b) u + b x_i <= c: toppra's interpolation discretisation
    (``canlinear_colloc_to_interpolate``) with the middle of each interval added. Rows on x alone
    (rod speeds, pump flow) are toppra's x bounds at the grid points, which also hold them at
    every interval's end; at its middle they are rows in u too. Where their bound bends up
    between the points (``x_bound_bends``) they are held that much tighter at the interval's
    middle and end (and at its start but for the path's first point, where a start rate on the
    bound must stay feasible), so that x, linear in s, stays under the bound between them too
    (the middle's tightening alone covers the first half of an interval to second order). The
    last point keeps its own rows. ``tighter`` (N-1,): every row of each interval held that much
    tighter (relative to its bound), for a law from a moving state, which cannot be stretched
    to cover a dynamic limit crossed between its points (``_solve``), except at the first
    point: the start's own rows and the bound on its x stay as they are. ``bounds``: their
    ``x_bounds``, when the caller has them.
    """
    (a, b, c), (am, bm, cm) = rows_at_points, rows_at_middles
    on_x, x_max, bends = bounds or x_bounds(rows_at_points, rows_at_middles)
    cm = np.where(on_x, cm * (1.0 - bends)[:, None], cm)
    each = np.zeros(grid.size - 1) if tighter is None else np.asarray(tighter, dtype=float)
    around = np.maximum(np.append(bends + each, 0.0), np.insert(bends + each, 0, 0.0))
    around[0] = 0.0         # the start's bound as it is (its middle's holds the first bend)
    x_max = x_max * (1.0 - around)
    delta = np.diff(grid)[:, None]
    a, b, c = a[:, ~on_x], b[:, ~on_x], c[:, ~on_x]
    a_end = a[1:] + 2.0 * delta * b[1:]
    a_mid = am + delta * bm
    c_end = c[1:]
    if tighter is not None:
        t = each[:, None]
        cm, c_end = cm - t * np.abs(cm), c_end - t * np.abs(c_end)
        c = np.vstack([c[:1], c[1:-1] - t[1:] * np.abs(c[1:-1]), c[-1:]])
    last = lambda x, y: np.vstack([x, y[-1:]])     # the last point: its own rows again
    own_a, own_b, own_c = (np.pad(v, ((0, 0), (0, am.shape[1] - v.shape[1]))) for v in (a, b, c))
    return (np.hstack([a, last(a_mid, own_a), last(a_end, a)]),
            np.hstack([b, last(bm, own_b), last(b[1:], b)]),
            np.hstack([c, last(cm, own_c), last(c_end, c)]), x_max)


def x_bounds(rows_at_points, rows_at_middles):
    """The rows on x alone (R,) bool, the bound they put on x at the grid points (N,) and how
    much tighter it is held over each interval where it bends up, relative (N-1,): twice
    ``x_bound_bends`` (``interval_rows``)."""
    (a, b, c), (_am, bm, cm) = rows_at_points, rows_at_middles
    on_x = np.all(a == 0, axis=0) & np.all(b >= 0, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_max = np.min(np.where(b[:, on_x] > 0, c[:, on_x] / b[:, on_x], np.inf), axis=1,
                       initial=X_CAP)
    return on_x, x_max, 2.0 * x_bound_bends(x_max, bm[:, on_x], cm[:, on_x])


def x_bound_bends(bound, b_middle, c_middle) -> np.ndarray:
    """(N-1,) how far x = s'^2, linear in s along an interval, could cross the bound the rows on
    x alone (rod speeds, pump flow: ``bound`` (N,) at the grid points, rows ``b x <= c`` (N-1, K)
    at the middles) put on it between the interval's ends and its middle, where it is held,
    relative to the bound: where the bound bends up (convex, below its chords, as the flow's
    Q^2 / (sum_j A_j |c1_j|)^2 does where the rods' rates change fast) a chord from an end to
    the middle crosses it by an eighth of its second difference over the interval (the
    quadratic through its three values); 0 where it bends down."""
    with np.errstate(divide="ignore", invalid="ignore"):
        middle = np.min(np.where(b_middle > 0, c_middle / b_middle, np.inf), axis=1,
                        initial=X_CAP)
        bend = (bound[:-1] + bound[1:] - 2.0 * middle) / (8.0 * middle)
    return np.where(np.isfinite(bend), np.clip(bend, 0.0, 0.25), 0.0)


X_CAP = 1e12
"""Largest (ds/dt)^2 toppra may choose, 1/s^2: where no limit binds (a joint that does not move)."""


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


def checked_paths(problem: PlanProblem):
    """The problem's path as checked joint paths, one per segment, each paired with its tip path
    (``None`` for a joint-space path, whose waypoints are validated first)."""
    if isinstance(problem.path, JointPath):
        validate_joint_waypoints(problem)
        return [(checked_joint_path(problem.machine, problem.path.waypoints), None)]
    return [(checked_tip_following_path(problem.machine, tip_path), tip_path)
            for tip_path in problem.path.segments]


class _Coefficients:
    """Rod coefficients c1, c2, c3 (``peaks.rod_coefficients``) at the points of a grid in s and
    at the middles of its intervals, from one jet evaluation of the path."""

    def __init__(self, machine, path, grid: np.ndarray, values=None) -> None:
        """``values``: (points, middles) of an earlier evaluation on the same grid."""
        self.machine, self.path, self.grid = machine, path, grid
        if values is None:
            middles = 0.5 * (grid[:-1] + grid[1:])
            both = self.at(np.concatenate([grid, middles]))
            values = (tuple(c[:grid.size] for c in both), tuple(c[grid.size:] for c in both))
        self.points, self.middles = values

    def at(self, s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return rod_coefficients(self.machine, *self.path.derivatives(s))

    def refined(self, grid: np.ndarray) -> "_Coefficients":
        """The same at a finer grid that contains this one: only new points are evaluated."""
        new = object.__new__(_Coefficients)
        new.machine, new.path, new.grid = self.machine, self.path, grid
        middles = 0.5 * (grid[:-1] + grid[1:])
        old = np.concatenate([self.grid, 0.5 * (self.grid[:-1] + self.grid[1:])])
        old_values = [np.concatenate([p, m]) for p, m in zip(self.points, self.middles)]
        wanted = np.concatenate([grid, middles])
        order = np.argsort(old)
        position = np.clip(np.searchsorted(old[order], wanted), 0, old.size - 1)
        known = old[order][position] == wanted
        values = [np.empty((wanted.size, 3)) for _ in range(3)]
        fresh = self.at(wanted[~known])
        for value, old_value, fresh_value in zip(values, old_values, fresh):
            value[known] = old_value[order][position[known]]
            value[~known] = fresh_value
        new.points = tuple(v[:grid.size] for v in values)
        new.middles = tuple(v[grid.size:] for v in values)
        return new


def _tightened(limits, factor: float):
    """``limits`` with every limit times ``factor`` (areas unchanged)."""
    return dataclasses.replace(
        limits, max_speed=limits.max_speed * factor,
        max_acceleration=limits.max_acceleration * factor,
        max_extend_speed=limits.max_extend_speed * factor,
        max_retract_speed=limits.max_retract_speed * factor,
        max_pump_flow=None if limits.max_pump_flow is None else limits.max_pump_flow * factor)


def _signal_limits(limits) -> np.ndarray:
    """The limit of each of the 13 rod signals (``peaks.rod_signals``)."""
    flow = np.inf if limits.max_pump_flow is None else limits.max_pump_flow
    return np.concatenate([limits.max_extend_speed, limits.max_retract_speed,
                           limits.max_acceleration, limits.max_acceleration, [flow]])


@dataclass(frozen=True, eq=False)
class ToppraSegment(SegmentMotion):
    """toppra's law along a path, stretched to 1 s, with the path's rod coefficients at the law's
    grid points and the middles of its intervals (``_Coefficients``, kept across refinements):
    the motion's values at the knots of its exact peak search, without a new jet pass."""

    coefficients: _Coefficients | None = None

    def rod_grid(self, machine):
        """(t (P, 3), the searched rod signals (P, 3, 20), their time derivatives (P, 3, 20)):
        at each grid interval's start, where s reaches its middle, and its end (s), one-sided
        (the interval's own s''), from the kept coefficients (``peaks.peaks_of``'s ``grid``)."""
        law, c = self.law, self.coefficients
        r, u, tau = law.rates, law.accelerations, law.starts
        x = r**2
        middle_r = np.sqrt(0.5 * (x[:-1] + x[1:]))
        middle_tau = tau[:-1] + np.diff(law.grid) / (r[:-1] + middle_r)  # x is linear in s
        t = np.column_stack([tau[:-1], middle_tau, tau[1:]])
        parts = [rod_signals(machine, *rod_motion(*coefficients, rate, u, np.zeros_like(u)))
                 for coefficients, rate in (((k[:-1] for k in c.points), r[:-1]),
                                            (c.middles, middle_r),
                                            ((k[1:] for k in c.points), r[1:]))]
        return (t, np.stack([p[0] for p in parts], axis=1),
                np.stack([p[1] for p in parts], axis=1))


def _exact_peaks(problem, path, coefficients: _Coefficients, law: "ConstantAccelerationLaw"):
    """Exact maxima of the 13 rod signals of toppra's law (constant s'' per grid interval)
    stretched to 1 s, per interval too (``peaks.Peaks``): the exact peak search of the segment's
    motion (``peaks.motion_peaks``) with its grid from the kept coefficients
    (``ToppraSegment.rod_grid``), and the limits in that time: rates times the law's duration,
    accelerations times its square. Two steps (``peaks.peaks_of``: the bracket's cubic, then a
    secant step): the value within 5e-16 of the peak on the presets, where three secant steps
    left 6e-14 on digging."""
    d = law.duration
    unit_limits = _signal_limits(problem.limits) * np.concatenate(
        [np.full(6, d), np.full(6, d * d), [d]])
    piece = ToppraSegment(path, law, 1.0, coefficients)
    motion = PlanMotion.of_piece(piece, 1.0, law.switch_times)
    return motion_peaks(problem.machine, motion, 3, floor=unit_limits).signals, \
        unit_limits


def scaled_rows(rows):
    """Rows ``a u + b x <= c`` scaled to bounds of magnitude 1 (or 0), and the x bounds: the
    form the controllable sets' tolerance (and toppra's absolute ones) are meant for."""
    a, b, c, x_max = rows
    with np.errstate(divide="ignore"):
        scale = np.where(c != 0, 1.0 / np.abs(c), 1.0)
    return a * scale, b * scale, np.sign(c), x_max


def _toppra_rates(grid, rows, sd_start: float, sd_end: float) -> np.ndarray:
    """The time-optimal s' (1/s) at the grid points from sd_start to sd_end: TOPP-RA's
    controllable sets (its backward pass, ``controllable_sets``), then its greedy forward pass
    (the largest u each step that the rows and the next controllable set allow, a closed-form
    1-D LP). Both compiled; toppra's own forward pass lowers every x by 1e-4 after choosing u,
    which makes the law's real u on that interval break a braking limit on fine grids."""
    controllable = _controllable(grid, rows, sd_end)
    if controllable is None:
        raise Infeasible("no motion along the path keeps the rod limits"
                         + (" and reaches the end velocity" if sd_end > 0 else ""),
                         field="end_velocity" if sd_end > 0 else "path")
    fastest = float(np.sqrt(max(controllable[0, 1], 0.0)))
    if sd_start > fastest * (1.0 + 1e-9) + 1e-12:
        raise start_too_fast(sd_start, fastest)
    return np.sqrt(_forward_pass(grid, rows, controllable, sd_start**2))


def start_too_fast(sd_start: float, fastest: float) -> Infeasible:
    """The answer to a start path rate (1/s) over the ``fastest`` one the limits can follow."""
    return Infeasible(f"start_velocity is too fast for the rod limits: the path rate "
                      f"{sd_start:.4g} 1/s at the start against at most {fastest:.4g} 1/s "
                      "from which the rest of the path can be followed within them",
                      field="start_velocity", value=sd_start, limit=fastest)


def fastest_start_rate(problem: PlanProblem, path, sd_end: float = 0.0) -> float:
    """The fastest path rate s' (1/s) at the start of ``path`` from which the rest of it can be
    followed to ``sd_end`` within the limits: TOPP-RA's controllable set at s = 0 on the path's
    first grid (its backward pass alone), a bound no method's moving start can beat (0 when
    no motion along the path keeps the limits)."""
    grid = initial_grid(path)
    rows = toppra_rows(held_problem(problem), path, _Coefficients(problem.machine, path, grid))
    controllable = _controllable(grid, rows, sd_end)
    return 0.0 if controllable is None else float(np.sqrt(max(controllable[0, 1], 0.0)))


def kinematic_law(problem: PlanProblem, path, sd_start: float = 0.0,
                  sd_end: float = 0.0) -> ConstantAccelerationLaw:
    """TOPP-RA's time-optimal law along ``path`` from the path rate ``sd_start`` to ``sd_end``
    (1/s) within the rod limits on the path's first grid, unrefined and without the held start:
    a guess for methods that plan more (the jerk-limited one's from a moving state)."""
    grid = initial_grid(path)
    rows = toppra_rows(held_problem(problem), path, _Coefficients(problem.machine, path, grid))
    return ConstantAccelerationLaw(grid, _toppra_rates(grid, rows, sd_start, sd_end))


def _controllable(grid, rows, sd_end: float) -> np.ndarray | None:
    """TOPP-RA's controllable sets of x = s'^2 at the grid points (its backward pass, compiled)
    to ``sd_end``, (N, 2); None when no motion along the path keeps the rows."""
    a, b, c, x_max = scaled_rows(rows)
    controllable = controllable_sets(2.0 * np.diff(grid), a, b, c,
                                     np.ascontiguousarray(x_max, dtype=float),
                                     sd_end**2, sd_end**2)
    return None if np.isnan(controllable).any() else controllable


def _forward_pass(grid, rows, controllable, x_start: float) -> np.ndarray:
    """x = s'^2 at the grid points: from ``x_start``, the largest u at each step with
    a u + b x_i <= c and x_i + 2 delta u in the next controllable set (within the x bounds)."""
    a, b, c, _x_max = rows
    with np.errstate(divide="ignore", invalid="ignore"):
        ceiling = np.where(a > 0, c / a, np.inf)        # u <= ceiling - slope x on a > 0 rows
        slope = np.where(a > 0, b / a, 0.0)
    return greedy_steps(2.0 * np.diff(grid), ceiling, slope,
                        np.ascontiguousarray(controllable[:, 1]),
                        np.ascontiguousarray(controllable[:, 0]), float(x_start))


def _refine(grid: np.ndarray, over: np.ndarray) -> np.ndarray:
    """``grid`` with the intervals ``over`` (bool, (N-1,)) and their neighbours cut in four."""
    near = over.copy()
    near[1:] |= over[:-1]
    near[:-1] |= over[1:]
    i = np.nonzero(near)[0]
    extra = grid[i, None] + np.diff(grid)[i, None] * np.array([0.25, 0.5, 0.75])
    return np.union1d(grid, extra.ravel())


def _gain_cuts(grid, at_points, bounds, rates) -> np.ndarray | None:
    """(N-1,) how many pieces to cut each grid interval into where the law's constant s'' costs
    time (1: as it is), or None when that is not worth a solve.

    On an interval where a row of s'' binds, the law's u is the least of the bounds the rows put
    on it at the interval's start, middle and end; the optimum follows the bound and gains about
    2 h (their Simpson mean - u) in x = s'^2 over the interval (``interval_gains``; braking the
    same with the lower bounds). On a bound on x alone (a rod speed, the pump flow) that bends
    up, the law is held under it by its bend over the interval (``x_bounds``). Both fall as h^2
    when the interval is cut: the gain relative to x, over ``GAIN_TOLERANCE``, asks for as many
    pieces (``GAIN_CUTS`` at most). Where the intervals it would cut weigh, by their time, less
    than ``GAIN_FLOOR`` of the law's duration (the presets), a solve costs more than it gains."""
    (a, b, c), (am, bm, cm) = at_points
    _on_x, x_max, bends = bounds
    x = rates**2
    h = np.diff(grid)
    relative = relative_gains(h, x, *(np.asarray(v, dtype=float) for v in (a, b, c, am, bm, cm)))
    # on a bound on x that bends up, the law is held under it by the bend (``x_bounds``)
    on_bound = np.maximum(x[:-1] / x_max[:-1], x[1:] / x_max[1:]) >= 1.0 - 2.0 * bends - 1e-6
    relative = np.maximum(relative, np.where(on_bound, bends, 0.0))
    pieces = np.clip(np.ceil(relative / GAIN_TOLERANCE), 1.0, GAIN_CUTS)
    dt = 2.0 * h / (rates[:-1] + rates[1:])
    if np.sum((dt * relative)[pieces > 1]) < GAIN_FLOOR * np.sum(dt):
        return None
    return pieces


def _cut(grid, pieces):
    """``grid`` with each interval cut into ``pieces`` (N-1,) equal ones."""
    count = pieces.astype(int) - 1
    k = np.repeat(np.arange(count.size), count)                # the interval of each new point
    j = np.arange(k.size) - np.repeat(np.cumsum(count) - count, count) + 1
    return np.union1d(grid, grid[k] + np.diff(grid)[k] * j / pieces[k])


def initial_grid(path) -> np.ndarray:
    """toppra's first grid along ``path``: ``GRID_POINTS`` graded to the ends (``END_GRADING``),
    where the motion starts and stops; on a spline (joint or tip waypoints) evenly spaced in
    each waypoint interval, ``GRID_POINTS_PER_INTERVAL`` or more (``GRID_POINTS`` in all at
    least), the first and the last interval's graded instead where that grading has more
    points there."""
    sigma = np.linspace(0.0, 1.0, GRID_POINTS)
    graded = sigma - END_GRADING * np.sin(2.0 * np.pi * sigma) / (2.0 * np.pi)
    knots = path_knots(path)
    if knots is None or knots.size < 3:
        return graded
    intervals = knots.size - 1
    per = max(GRID_POINTS_PER_INTERVAL, -(-(GRID_POINTS - 1) // intervals))
    pieces = [knots[:-1, None] + np.diff(knots)[:, None] * np.linspace(0.0, 1.0, per + 1)[:-1]]
    for k, inside in ((0, graded < knots[1]), (intervals - 1, graded > knots[-2])):
        if inside.sum() > per:
            pieces[0][k] = np.nan             # this end's interval: graded
            pieces.append(graded[inside])
    grid = np.concatenate([p.ravel() for p in pieces] + [[0.0, 1.0]])
    return np.unique(grid[np.isfinite(grid)])


def path_knots(path) -> np.ndarray | None:
    """The waypoints' values of s along a spline path (joint waypoints, or a tip path's), None
    along a line or a parabola."""
    knots = getattr(path, "knots", None)
    if knots is None:
        knots = getattr(getattr(path, "tip_path", None), "knots", None)
    return None if knots is None else np.asarray(knots, dtype=float)


def held_problem(problem: PlanProblem) -> PlanProblem:
    """``problem`` with every kinematic limit ``TOPPRA_MARGIN`` tighter, as toppra holds them
    (the tightened limits made once per ``RodLimits`` object and kept with it, as the dynamic
    limits made from them are: ``constraints.dynamic_limits``)."""
    kept = problem.limits.__dict__
    if "_held" not in kept:
        kept["_held"] = _tightened(problem.limits, 1.0 - TOPPRA_MARGIN)
    return dataclasses.replace(problem, limits=kept["_held"])


def toppra_rows(problem: PlanProblem, path, coefficients: "_Coefficients", tighter=None):
    """The seam's rows of every grid interval (``interval_rows``, ``tighter`` there) at
    ``coefficients.grid``."""
    return interval_rows(coefficients.grid, *point_rows(problem, path, coefficients), tighter)


def point_rows(problem: PlanProblem, path, coefficients: "_Coefficients", own=None):
    """The seam's rows (a, b, c) at the points of ``coefficients.grid`` and at the middles of its
    intervals, from one evaluation (``own`` as ``seam_rows``)."""
    grid = coefficients.grid
    middles = 0.5 * (grid[:-1] + grid[1:])
    both = seam_rows(problem, path, np.concatenate([grid, middles]),
                     *(np.concatenate([p, m]) for p, m in zip(coefficients.points[:2],
                                                              coefficients.middles[:2])), own)
    return tuple(r[:grid.size] for r in both), tuple(r[grid.size:] for r in both)


def _held_rows(rows, grid, until: float, acceleration: float):
    """``rows`` with two more: s'' = ``acceleration`` on every interval that ends by ``until``
    (u <= it and -u <= -it), nothing elsewhere (0 <= 1)."""
    a, b, c, x_max = rows
    held = grid[1:] <= until * (1.0 + 1e-12)
    held = np.append(held, False)           # the last point has no interval
    extra_a = np.where(held[:, None], [[1.0, -1.0]], 0.0)
    extra_c = np.where(held[:, None], [[acceleration, -acceleration]], 1.0)
    return (np.hstack([a, extra_a]), np.hstack([b, np.zeros_like(extra_a)]),
            np.hstack([c, extra_c]), x_max)


def _solve(problem: PlanProblem, path, sd_start: float = 0.0, sd_end: float = 0.0,
           hold: float | None = None, own=None, grid=None, light: bool = False):
    """toppra's time law along one segment (held within every limit between grid points, by local
    refinement where the exact peak search finds an overshoot), its exact peaks stretched to
    1 s, and what it reports. ``hold``: the path acceleration s'' (1/s^2) held from the start,
    moving or at rest, for ``START_HOLD`` (a first interval at that s''). ``own``: an earlier
    law, at whose rod speeds the dynamic rows' tangents are taken (``seam_rows``); the dense
    check then takes them at the new law's own (the friction credited in both: ``seam_rows``).
    ``grid``: the grid to start from (the earlier law's, refined where it needed it), if not
    ``initial_grid``'s. ``light``: (the law of the first solve alone, unchecked, and its grid's
    ``_Coefficients``)."""
    started = time.perf_counter()
    start_grid = grid
    grid = initial_grid(path) if grid is None else grid
    held_until = None
    if hold is not None:
        held_until = sd_start * START_HOLD + 0.5 * hold * START_HOLD**2
        if not 0.0 < held_until < 0.5:
            raise Infeasible("the start_acceleration cannot be held along the path for "
                             f"{START_HOLD * 1e3:g} ms", field="start_acceleration")
        later = grid[grid > held_until * (1.0 + 1e-6)]
        grid = np.concatenate([[0.0, held_until], later])
    values = None
    if held_until is None and start_grid is None:   # the path's own: kept with a prepared path
        def evaluated():
            first = _Coefficients(problem.machine, path, grid)
            return first.points, first.middles
        values = derived(path, "toppra coefficients", evaluated)
    coefficients = _Coefficients(problem.machine, path, grid, values)
    held = held_problem(problem)
    refinements = tightenings = gain_rounds = 0
    # a law from a moving state cannot be stretched: held within the dynamic limits between
    # its grid points too, its rows a little tighter from the start (not at its first point)
    moving = (sd_start > 0.0 or sd_end > 0.0 or hold is not None) and bool(load_limits(problem))
    tighter = np.full(grid.size - 1, MOVING_TIGHTENING if moving
                      else OWN_TIGHTENING if own is not None else 0.0)
    load_stretch = at_points = None
    while True:
        if at_points is None:       # a new grid (a tightening keeps it, and its rows)
            at_points = point_rows(held, path, coefficients, own)
            bounds = x_bounds(*at_points)
        rows = interval_rows(grid, *at_points, tighter, bounds)
        if held_until is not None:
            rows = _held_rows(rows, grid, held_until, hold)
        try:
            rates = _toppra_rates(grid, rows, sd_start, sd_end)
        except Infeasible:
            if not tighter.any():
                raise
            # the tightening lowered the fastest start rate below the one given (a start on a
            # limit): never that. The first intervals are left as they are, twice as many each
            # time, and the law has them to reach the tighter rows after them.
            free = 2 * max(1, int(np.argmax(tighter > 0.0)))
            tighter = np.where(np.arange(tighter.size) < free, 0.0, tighter)
            continue
        law = ConstantAccelerationLaw(grid, rates)
        if light:
            return law, coefficients
        found, limits = _exact_peaks(problem, path, coefficients, law)
        ratio = np.max(found.per_piece / limits, axis=1)
        over = ratio > 1.0 - 0.5 * TOPPRA_MARGIN
        # the dynamic limits between the rows' points, on the dense check's own grid (a notch
        # in them, the outlet chamber's near its zero-speed load, is narrower than an interval)
        dynamic = (dense_load_check(problem, path, law, full_coefficients(problem.machine, path),
                                    dense_times(law), None if own is None else law.duration,
                                    own is not None)
                   if load_limits(problem) else None)
        breached = ratio.max() > 1.0
        if dynamic is not None:
            dynamic_over = dynamic.over(grid, law.duration * (1.0 + DYNAMIC_REFINE_ABOVE))
            breached |= bool(dynamic_over.any())
            over |= dynamic_over
            load_stretch = float(dynamic.shortest.max()) if dynamic.feasible else None
        if not breached and load_stretch is not None:
            # checked exactly, from rest too (the plan takes it as the exact stretch): the
            # dense check's local maxima that could reach the duration refined (none when
            # they are all below it by more than the band refined), also where the dense
            # check asks for a stretch (its largest is then the least the law needs)
            if load_stretch >= (1.0 - STRETCH_BAND) * law.duration:
                load_stretch = dynamic.exact(problem, path, law, full_coefficients(
                    problem.machine, path), law.duration)
        if not breached and moving and load_stretch is not None:
            excess = (load_stretch / law.duration) ** 2 - 1.0 + 2.0 * TIGHTENING_FLOOR
            if excess > 0.0 and tightenings < TIGHTENINGS:
                tighter = tighter + 2.0 * excess * dynamic.near(grid, law.duration,
                                                                TIGHTENING_BAND)
                tightenings += 1
                continue
        # where the law's constant s'' costs time, cut (with the refinement of a breach, if
        # any: one solve for both)
        cuts = (_gain_cuts(grid, at_points, bounds, rates)
                if not moving and gain_rounds < GAIN_ROUNDS else None)
        refine = breached and refinements < REFINEMENTS
        if cuts is None and not refine:
            break
        old_grid, at_points = grid, None
        if refine:
            grid = _refine(grid, over)
            refinements += 1
        if cuts is not None:
            grid = np.union1d(grid, _cut(old_grid, cuts))
            gain_rounds += 1
        tighter = tighter[np.searchsorted(old_grid, 0.5 * (grid[:-1] + grid[1:])) - 1]
        coefficients = coefficients.refined(grid)
    if held_until is not None:
        u = np.diff(rates**2) / (2.0 * np.diff(grid))
        first = grid[1:] <= held_until * (1.0 + 1e-12)
        miss = np.abs(u[first] - hold).max()
        if miss > 1e-9 * max(abs(hold), sd_start**2) + 1e-12:
            raise Infeasible(f"the start path acceleration {hold:.6g} 1/s^2 cannot be held for "
                             f"{START_HOLD * 1e3:g} ms within the rod limits (the closest is "
                             f"{u[first][0]:.6g} 1/s^2)", field="start_acceleration",
                             value=hold, limit=float(u[first][0]))
    peaks = cylinder_peaks(found.value)
    return law, peaks, {"toppra_duration": law.duration, "grid_points": int(grid.size),
                        "refinements": refinements, "tightenings": tightenings,
                        "worst_ratio": float(ratio.max()),
                        "solve_time": time.perf_counter() - started}, dynamic, load_stretch


OWN_ROUNDS = 4
"""Solves at most with the dynamic rows' tangents at the last law's own rod speeds."""
OWN_TOLERANCE = 1e-4
"""Relative change of the duration at which they stop."""
OWN_BAND = 1e-3
"""An outlet chamber's row binds where it asks for this fraction of the law's duration or more."""


def _own_speed_solve(problem: PlanProblem, path, sd_start: float, sd_end: float,
                     hold: float | None, duration: float | None = None):
    """``_solve`` and, when its load stretch is exact, the first law's duration (s: from it on
    that law, stretched, is planned instead; None: the plan's check takes the stretch), then,
    from rest to rest where an outlet chamber's row binds (its w(L)^2 is held by a tangent,
    taken at the load where w is the rod's reachable speed: below the limit where the law is
    slower, and the seal friction is counted at its largest where it eases the row), solved
    again with every dynamic row's tangents at the last law's own rod speeds and the friction
    there counted where it eases a row too (``load_limits.own_speed_rounds``, with
    ``PathPoints.friction_credit``: a model exact at that law, no longer a bound), until the
    duration settles (every row a little tighter, ``OWN_TIGHTENING``). That law is taken if the
    exact limits hold it (``law_ratio``, each limit's own check on its dense grid, refined) and
    it is shorter than the first. Laws whose outlet rows do not bind, laws from or to a moving
    state (which cannot be stretched), and a plan of a given duration at least the first's
    (``duration``, s: the first law, whose rows hold it at every longer duration, stretched to
    it; a law at the exact outlet limit does not always come back within it when slowed down)
    are solved once, and so are paths where gravity and soil alone break a row somewhere (the
    plan's check names it: no speed helps, with the soil at its full magnitude)."""
    first = _solve(problem, path, sd_start, sd_end, hold)
    law, dynamic = first[0], first[3]
    planned = max(law.duration, first[4] or 0.0)   # s, stretched where its check asks
    if (dynamic is None or not dynamic.feasible or sd_start > 0.0 or sd_end > 0.0
            or hold is not None or (duration is not None and duration >= planned)
            or not _outlet_binds(problem, dynamic, law.duration)):
        return first, None
    laws = {planned: (law, None)}

    def again(reference: float):        # the rows only, on the earlier law's grid
        earlier = laws[reference][0]
        law, coefficients = _solve(problem, path, sd_start, sd_end, hold, own=earlier,
                                   grid=earlier.grid, light=True)
        laws[law.duration] = law, coefficients
        return law.duration, (law, coefficients)

    _, settled = own_speed_rounds(again, planned, 0.0, OWN_ROUNDS, OWN_TOLERANCE)
    if settled is None:
        return first, None
    last, coefficients = settled
    # checked as a solve checks it (the exact rod peaks), and by the exact dynamic limits
    found, limits = _exact_peaks(problem, path, coefficients, last)
    worst = float(np.max(found.per_piece / limits))
    if (worst <= 1.0 and last.duration < planned and law_ratio(
            problem, path, last, last.duration, dense_times(last)) <= 1.0 - EXACT_MARGIN):
        report = {**first[2], "toppra_duration": last.duration,
                  "grid_points": int(last.grid.size), "worst_ratio": worst}
        return (last, cylinder_peaks(found.value), report, None, last.duration), planned
    solved = _solve(problem, path, sd_start, sd_end, hold, own=last, grid=last.grid)
    law = solved[0]
    ratio = law_ratio(problem, path, law, law.duration, dense_times(law))
    if ratio > 1.0 - EXACT_MARGIN or law.duration >= planned:
        return first, None      # (a stretch would not help: slower lowering raises the outlet's)
    return solved[:4] + (law.duration,), planned


def _outlet_binds(problem: PlanProblem, dynamic, duration: float) -> bool:
    """Whether an outlet chamber's row asks for ``OWN_BAND`` of ``duration`` (s) or more on the
    dense check's points (``DenseLoadCheck``): its rows taken only where some dynamic row does."""
    near = dynamic.shortest >= (1.0 - OWN_BAND) * duration
    if not near.any():
        return False
    s, s1, s2, points = dynamic.points
    forces = PathForces.from_stacked(points.forces.stacked()[near])
    outlet = load_limits(problem)[1]
    rows = outlet.rows(PathPoints(points.c1[near], points.c2[near], forces))
    need = stretch_needs(rows, s2[near], (s1 * s1)[near]).max(initial=0.0)
    return bool(np.sqrt(need) >= (1.0 - OWN_BAND) * duration)


def _boundary_rates(problem: PlanProblem, paths) -> tuple[float, float, float | None]:
    """The path rates (1/s) at the start and the end that give the boundary joint velocities,
    and the start path acceleration to hold (None: not given), or an ``InvalidProblem`` naming
    a rate that does not lie along the path (or points backwards) or an end acceleration (toppra's
    law is bang-bang: its s'' at a rest end is chosen by the limits)."""
    b = problem.boundary
    if np.any(b.end_acceleration):
        raise InvalidProblem(
            f"end_acceleration {np.round(b.end_acceleration, 6).tolist()} rad/s^2 cannot be "
            "honoured by toppra: its time-optimal law chooses s'' at every point from the limits "
            "(bang-bang), so the joint acceleration at a rest end is whatever the limits allow; "
            "use quintic or min_jerk for a given end acceleration",
            field="end_acceleration", value=np.asarray(b.end_acceleration).tolist(),
            limit=[0.0, 0.0, 0.0])
    rates = []
    for name, path, s in (("start_velocity", paths[0][0], 0.0),
                          ("end_velocity", paths[-1][0], 1.0)):
        velocity = np.asarray(getattr(b, name), dtype=float)
        if not np.any(velocity):
            rates.append(0.0)
            continue
        tangent = path.derivatives(np.array([s]), order=2)[1][0]
        rate = rate_along(tangent, velocity, name, "rad/s")
        if rate < 0:
            raise InvalidProblem(f"{name} points backwards along the path (s' = {rate:.6g} "
                                 "1/s): a path is followed from its start to its end",
                                 field=name, value=velocity.tolist(), limit=0.0)
        rates.append(rate)
    hold = None
    # held for START_HOLD, moving or at rest; from a moving start a stated zero too (at rest a
    # zero is the law's own start: it steps to the limits' acceleration as at any grid point)
    if np.any(b.start_acceleration) or (b.start_acceleration_given and rates[0] > 0.0):
        hold = path_rates(paths[0][0], 0.0, b.start_velocity, b.start_acceleration)[1]
        if rates[0] == 0.0:
            forwards_from_rest(hold, b.start_acceleration)
    return rates[0], rates[1], hold


def plan(problem: PlanProblem) -> PlanResult:
    """The time-optimal plan along ``problem.path`` under the rod limits.

    toppra gives the law; the exact peak search of the law between grid points refines the grid
    locally where it finds an overshoot and solves again (``_solve``). Boundary velocities along
    the path are honoured (toppra's sd_start, sd_end; then only the shortest duration, which
    stretching would break); with ``duration`` given at rest, the law is stretched to it.
    (The other methods' durations on the same path: ``benchmarks/planner_comparison.py``.)
    """
    paths = checked_paths(problem)
    sd_start, sd_end, hold = _boundary_rates(problem, paths)
    segments, reports = [], []
    for k, (path, tip_path) in enumerate(paths):
        try:
            (law, peaks, report, dynamic, load_stretch), safe = _own_speed_solve(
                problem, path, sd_start if k == 0 else 0.0,
                sd_end if k == len(paths) - 1 else 0.0, hold if k == 0 else None,
                # a duration given: this segment's share of it is known only for one segment
                problem.duration if len(paths) == 1 or problem.duration is None else np.inf)
        except (Infeasible, SolverFailed):
            # no motion at all where gravity and soil alone break a limit: say where and why
            check_feasible_at_some_speed(problem, path, path_coefficients(problem, path),
                                         np.linspace(0.0, 1.0, COEFFICIENT_POINTS), tip_path)
            raise
        shortest = law.duration
        if report["worst_ratio"] > 1.0:   # refinement did not clear it: stretch (never seen)
            shortest = shortest_by_scaling(peaks, problem.limits, MARGIN)
        report["retimed_by"] = shortest / law.duration
        moving = ((k == 0 and (sd_start > 0 or hold is not None))
                  or (k == len(paths) - 1 and sd_end > 0))
        known = {} if dynamic is None else {"dense_points": dynamic.points}
        if load_stretch is not None:      # else the plan's check names it
            known["load_stretch"] = load_stretch
            known["load_exact"] = safe is not None
            if safe is not None:
                known["load_safe"] = safe
        segments.append(Segment(path, law, shortest, peaks, tip_path, moving, **known))
        reports.append(ToppraReport(**report))
    if (sd_start or sd_end or hold is not None) and problem.duration is not None:
        shortest = sum(segment.shortest for segment in segments)
        if abs(problem.duration - shortest) > 1e-9 * shortest:
            raise InvalidProblem(
                f"toppra plans with boundary velocities or a start acceleration are the shortest "
                f"only ({shortest:.6f} s here): omit duration (stretching the plan in time would "
                "change the boundary rates)", field="duration", value=problem.duration,
                limit=shortest)
        problem = dataclasses.replace(problem, duration=None)
    return plan_segments(problem, NAME, segments, PlanDiagnostics(toppra=tuple(reports)))
