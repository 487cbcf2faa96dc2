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
import numpy as np
from scipy.interpolate import CubicSpline

from planning.constraints.base import (PathPoints, RodMotion, Rows, Stretch, shortest_stretch,
                                       stretch_needs)
from planning.constraints.compiled_rows import dynamic_needs as compiled_needs
from planning.constraints.cylinder_force import FORCE_MARGIN, CylinderForce, bound_terms
from planning.constraints.outlet_pressure import PRESSURE_MARGIN, OutletPressure
from planning.constraints.pump_flow import PumpFlow
from planning.constraints.rod_acceleration import RodAcceleration
from planning.constraints.rod_speed import RodSpeed
from planning.constraints.valve_capacity import VALVE_MARGIN, ValveCapacity
from planning.dynamics.load import Load
from planning.dynamics.rod_forces import PathForces, RodForceModel, circuit
from planning.kinematics.cylinders import cylinder_derivatives
from planning.paths.prepared import JET_POINTS, derived, grid_jets

__all__ = ["CylinderForce", "FORCE_MARGIN", "OutletPressure", "PRESSURE_MARGIN", "PathPoints",
           "PumpFlow", "RodAcceleration", "RodMotion", "RodSpeed", "Rows", "Stretch",
           "VALVE_MARGIN", "ValveCapacity",
           "dynamic_limits", "dynamic_needs", "kinematic_limits", "motion_points", "path_forces", "rod_motion",
           "refined_maxima", "shortest_stretch", "side_times", "stretch_needs", "worst"]


def kinematic_limits(limits) -> tuple:
    """Rod speed by direction, rod acceleration and pump flow of ``RodLimits``."""
    return (RodSpeed(limits), RodAcceleration(limits), PumpFlow(limits))


def dynamic_limits(machine, limits) -> tuple:
    """Cylinder force, outlet pressure and valve capacity of ``machine``'s circuit (with
    ``limits``' rod speeds, where the friction bound is tangent), made once per machine and
    ``RodLimits`` object and kept with it (the outlet pressure's tables cost about 0.2 ms, and a
    plan asks for its limits a dozen times)."""
    kept = limits.__dict__.setdefault("_dynamic_limits", {}) if limits is not None else {}
    if machine not in kept:
        hydraulics = circuit(machine)
        kept[machine] = (CylinderForce(hydraulics, limits), OutletPressure(hydraulics, limits),
                         ValveCapacity(hydraulics, limits))
    return kept[machine]


def rows_at(constraints, points: PathPoints) -> Rows:
    """The rows of ``constraints`` at ``points``, side by side."""
    return Rows.join([c.rows(points) for c in constraints])


def dynamic_needs(constraints, points: PathPoints, u, x) -> tuple[np.ndarray, bool]:
    """For the dynamic limits of ``dynamic_limits`` (cylinder force, outlet pressure, valve
    capacity): the largest ``stretch_needs`` of their rows at each of the M ``points`` at
    (u, x) (M,), and whether every row's bound is >= 0 (gravity and soil alone leave them
    satisfiable), compiled without building the rows (``compiled_rows.dynamic_needs``)."""
    force, outlet, valve = constraints
    f = points.forces
    u, x = (np.require(np.broadcast_to(np.asarray(v, dtype=float), points.c1.shape[:1]),
                       requirements="W") for v in (u, x))
    need, lowest = compiled_needs(points.c1, f.inertia, f.quadratic, f.static, f.soil, u, x,
                                  bound_terms(force.circuit, force.limits), force.force_limits,
                                  *outlet.kernel_arguments(points), valve.valve,
                                  valve.margin**2, points.own(), points.friction_credit)
    return need, not np.any(lowest < 0)


FORCE_POINTS = JET_POINTS
"""Points in s at which a path's force terms are evaluated once per path and load."""


def _path_forces(machine, path, load: Load) -> tuple[np.ndarray, np.ndarray, CubicSpline]:
    """(s, stacked force terms, their cubic spline) on ``FORCE_POINTS`` values of s, kept with
    a prepared path per load."""
    def build():
        s, q, qs, qss, lever, _ = grid_jets(machine, path)
        values = RodForceModel.of(machine, load).path_terms(q, qs, qss, lever).stacked()
        return s, values, CubicSpline(s, values)

    return derived(path, ("forces", load), build)


def path_forces(machine, path, load: Load, s) -> PathForces:
    """The force terms of ``path`` at (M,) values of s: the kept grid's values where s is a
    sub-grid of it, else a cubic interpolation of them."""
    grid, values, spline = _path_forces(machine, path, load)
    s = np.asarray(s, dtype=float)
    stride, rest = divmod(FORCE_POINTS - 1, max(s.size - 1, 1))
    if not rest and s.size > 1 and np.array_equal(grid[::stride], s):
        return PathForces.from_stacked(values[::stride])
    return PathForces.from_stacked(spline(np.clip(s, 0.0, 1.0)))


def motion_points(machine, load: Load | None, q, qd, qdd) -> PathPoints:
    """A sampled motion as path points with (u, x) = (0, 1) (q_s = qd, q_ss = qdd: stretching
    it in time by k gives (0, 1/k^2))."""
    q, qd, qdd = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (q, qd, qdd))
    _, first, second = cylinder_derivatives(machine, q)
    forces = None if load is None else RodForceModel.of(machine, load).path_terms(q, qd, qdd)
    return PathPoints(first * qd, second * qd**2 + first * qdd, forces)


def rod_motion(machine, load: Load | None, q, qd, qdd, tip=None,
               derivatives=None) -> RodMotion:
    """Rod velocity, acceleration and (with a load) the required force of a sampled motion
    (``derivatives``: ``cylinder_derivatives(machine, q)``, if the caller has them)."""
    _, first, second = derivatives or cylinder_derivatives(machine, q)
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


REFINE_BAND = 1e-3
"""A local maximum within this fraction of its signal's largest on a grid is refined."""
REFINE_CANDIDATES = 1
"""Local maxima refined per signal, at most (the highest; the caller's denser grid covers the
others)."""
REFINE_ROUNDS = 3
REFINE_POINTS = 33
"""Nested grids of the refinement: each 16 times finer than the last (a bracket of 2 grid steps
cut in 32), three of them 4,096 times finer than the caller's grid: a smooth peak to ~1e-12, a
corner (an acceleration switch) to its slope times 1/4096 of a sample step. Each round costs a
pass of the linkage and the inverse dynamics (about 1 ms a call, 2 us a point): after the first,
the signals' brackets part, so three rounds of 33 points cost less than two of 129."""


def refined_maxima(signals_at, times, values, candidates: int = REFINE_CANDIDATES,
                   floor=None, band: float = REFINE_BAND) -> tuple[np.ndarray, np.ndarray]:
    """(the largest value (K,) of each of K signals of a continuous motion, when (K,) s):
    ``values`` (N, K) at ``times`` (N,) s, then up to ``candidates`` local maxima there per
    signal within ``band`` of its largest, the highest, refined on ``REFINE_ROUNDS``
    nested grids around each (``signals_at``: times (M,) -> (M, K)). No derivative is assumed
    (a peak may be a corner, where an acceleration switches, or the side of a jump), so never
    below a value given. ``floor`` (K,): only maxima within ``band`` of it or above are refined
    (a caller that needs the exact value only where it could reach the floor)."""
    best = values.max(axis=0)
    at = times[values.argmax(axis=0)]
    rises = np.zeros_like(values, dtype=bool)     # a local maximum: up to it, not after
    rises[1:-1] = (values[1:-1] > values[:-2]) & (values[1:-1] >= values[2:])
    rises[0], rises[-1] = values[0] > values[1], values[-1] > values[-2]
    target = best if floor is None else np.maximum(best, floor)
    with np.errstate(invalid="ignore"):     # an unbounded signal (inf) has nothing to refine
        close = rises & (values >= target - band * np.abs(target)) & (best > 0)
    # at most ``candidates`` per signal, the highest
    order = np.argsort(-np.where(close, values, -np.inf), axis=0)[:candidates]
    keep = np.take_along_axis(close, order, axis=0)
    index, signal = order[keep], np.nonzero(keep)[1]
    low = times[np.maximum(index - 1, 0)]
    high = times[np.minimum(index + 1, times.size - 1)]
    columns = np.arange(index.size)
    for _ in range(REFINE_ROUNDS if index.size else 0):
        # signals whose brackets coincide (a force and its ratio) share one evaluation
        # (one key per bracket: numpy's unique of rows is several times slower)
        keys, which = np.unique(low + 1j * high, return_inverse=True)
        brackets = np.column_stack([keys.real, keys.imag])
        grid = brackets[:, :1] + np.diff(brackets, axis=1) * np.linspace(0.0, 1.0,
                                                                           REFINE_POINTS)
        found = signals_at(grid.ravel()).reshape(len(brackets), REFINE_POINTS, -1)
        found = found[which.ravel(), :, signal]
        k = np.argmax(found, axis=1)
        centre = grid[which.ravel(), k]
        for c in np.nonzero(found[columns, k] > best[signal])[0]:     # few: refined peaks
            if found[c, k[c]] > best[signal[c]]:
                best[signal[c]], at[signal[c]] = found[c, k[c]], centre[c]
        step = (high - low) / (REFINE_POINTS - 1)
        low = np.maximum(centre - step, low)
        high = np.minimum(centre + step, high)
    return best, at


def _force_limits(hydraulics) -> tuple:
    """The cylinder force, valve capacity and outlet pressure limits whose ratios
    ``_force_signals`` reports (force and valve at their full values), made once per circuit
    (about 60 us; a plan's force peaks ask a few times)."""
    kept = _FORCE_LIMITS.get(id(hydraulics))
    if kept is None or kept[0] is not hydraulics:
        if len(_FORCE_LIMITS) >= 8:
            _FORCE_LIMITS.clear()
        kept = _FORCE_LIMITS[id(hydraulics)] = (hydraulics, (
            CylinderForce(hydraulics, None, margin=1.0),
            ValveCapacity(hydraulics, None, margin=1.0), OutletPressure(hydraulics, None)))
    return kept[1]


_FORCE_LIMITS: dict = {}
"""``_force_limits`` by the circuit's id, each with its circuit (so the id is not reused)."""


def _force_signals(hydraulics, motion: RodMotion, limits: tuple | None = None) -> np.ndarray:
    """(N, 12): |required force| (N), force, valve and outlet ratios (-) per cylinder
    (``limits``: ``_force_limits(hydraulics)``, if the caller has them)."""
    limits = _force_limits(hydraulics) if limits is None else limits
    return np.concatenate([np.abs(motion.force)] + [limit.ratios(motion) for limit in limits],
                          axis=1)


LEAST_PEAK_POINTS = 129
"""Points at least on which ``ForcePeaks.of_motion`` brackets a motion's maxima before it
refines them: coarser samples get a uniform grid beside them (finer ones cost nothing more)."""
MOTION_CANDIDATES = 3
"""Local maxima of each force signal refined by ``ForcePeaks.of_motion``, at most."""
KNOT_SIDE = 1e-12
"""Relative step (of the time, s) inside a smooth interval at which its one-sided value at a
knot is taken: a force jumps where an acceleration switches, and a time on a knot belongs to
one side only."""


def _knot_sides(motion) -> np.ndarray:
    """Times (s) just inside both ends of every smooth interval of a ``PlanMotion`` (its
    pieces' ``knots``), empty for a motion without knots."""
    knots = getattr(motion, "knots", None)
    if not knots:
        return np.zeros(0)
    ends = [start + np.asarray(k, dtype=float) for start, k in zip(motion.starts, knots)]
    low, high = (np.concatenate([e[:-1] for e in ends]), np.concatenate([e[1:] for e in ends]))
    step = KNOT_SIDE * np.maximum(np.abs(high), 1.0)
    wide = high - low > 4.0 * step
    low, high, step = low[wide], high[wide], step[wide]
    return np.concatenate([low + step, high - step])


def side_times(motion, times) -> np.ndarray:
    """The times (s) beside the knots of ``motion`` at which ``ForcePeaks.of_motion`` takes
    its one-sided values besides ``times`` (s, increasing): ``_knot_sides``, but not beside
    its start and end when ``times`` hold them (there the motion has one side only)."""
    sides = _knot_sides(motion)
    times = np.asarray(times, dtype=float)
    if sides.size and times.size:
        near = 2.0 * KNOT_SIDE * max(abs(float(times[-1])), 1.0)
        start, end = float(motion.starts[0]), float(motion.starts[-1])
        sides = sides[~(((times[0] == start) & (sides - start <= near))
                        | ((times[-1] == end) & (end - sides <= near)))]
    return sides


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
        return cls._of_signals(hydraulics, _force_signals(hydraulics, motion).max(axis=0))

    @classmethod
    def _of_signals(cls, hydraulics, best: np.ndarray) -> "ForcePeaks":
        """From the 12 maxima of ``_force_signals``."""
        return cls(best[0:3], hydraulics.extend_force, hydraulics.retract_force,
                   best[3:6], best[6:9], best[9:12])

    @classmethod
    def of_motion(cls, machine, load: Load, motion, times, sampled: RodMotion | None = None,
                  sides: RodMotion | None = None) -> "ForcePeaks":
        """The peaks of a continuous joint motion (``motion.at(t)`` -> q, q', q'', ...): on
        ``times`` (s; ``sampled``: the caller's rod motion there, if it has it) and, for a
        ``PlanMotion``, on each side of every knot, where an acceleration switches and a force
        jumps: its peak may be a one-sided value between two samples (``side_times``;
        ``sides``: the caller's rod motion there, if it has it), then the highest
        ``MOTION_CANDIDATES`` local maxima of each signal within ``REFINE_BAND`` of its largest
        refined around them (``refined_maxima``)."""
        hydraulics = circuit(machine)
        limits = _force_limits(hydraulics)

        def signals_at(t):
            q, qd, qdd = motion.at(t)[:3]
            return _force_signals(hydraulics, rod_motion(machine, load, q, qd, qdd), limits)

        times = np.asarray(times, dtype=float)
        values = (signals_at(times) if sampled is None
                  else _force_signals(hydraulics, sampled, limits))
        knots = side_times(motion, times)
        if sides is not None and sides.velocity.shape[0] != knots.size:
            raise ValueError(f"sides: the rod motion at the {knots.size} side_times, "
                             f"got {sides.velocity.shape[0]}")
        # coarse samples get a grid of the motion's own, so that the peaks do not depend on
        # the sampling (a sample or two can bracket no maximum at all)
        grid = (np.linspace(times[0], times[-1], LEAST_PEAK_POINTS)[1:-1]
                if 1 < times.size < LEAST_PEAK_POINTS else np.zeros(0))
        extra = np.concatenate([grid, knots])
        if extra.size:
            extra_values = (signals_at(extra) if sides is None else np.concatenate(
                [signals_at(grid) if grid.size else values[:0],
                 _force_signals(hydraulics, sides, limits)]))
            times = np.concatenate([times, extra])
            values = np.concatenate([values, extra_values])
            order = np.argsort(times, kind="stable")
            times, values = times[order], values[order]
        return cls._of_signals(hydraulics, refined_maxima(signals_at, times, values,
                                                          candidates=MOTION_CANDIDATES)[0])

    @staticmethod
    def worst(peaks: list["ForcePeaks"]) -> "ForcePeaks":
        first = peaks[0]
        return ForcePeaks(np.max([p.peak_force for p in peaks], axis=0), first.max_extend_force,
                          first.max_retract_force,
                          np.max([p.peak_force_ratio for p in peaks], axis=0),
                          np.max([p.peak_valve_ratio for p in peaks], axis=0),
                          np.max([p.peak_outlet_ratio for p in peaks], axis=0))
