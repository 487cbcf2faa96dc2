"""Exact peaks of a piecewise-smooth motion: what a plan's summary reports and its limits are
checked against.

A motion is split into pieces at the instants where a derivative may jump (a time law's switches,
spline knots); inside a piece every signal is smooth. Each signal comes with its derivative, so
a maximum inside a piece is a root of that derivative: the grid brackets it (a sign change from
+ to -), and steps to the maximum of the cubic through the bracket's values and slopes
(``_hermite_maximum``) locate it until what it can still rise is below 1e-15 of it (on
TOPP-RA's presets the first step alone puts the value within 1e-16 of the peak). Both ends of
every piece are evaluated from inside it (one-sided values at a switch), so a maximum just
before a knot is bracketed by the piece's last grid points and refined like any other.

Rod signals (``rod_signals``): rod velocity and acceleration of each cylinder in both directions
and the pump flow, with their time derivatives, from the rod coefficients along a curve q(r)
(``rod_coefficients``: dL/dr, d2L/dr2, d3L/dr3 by exact jets) and the rate r(t); where a method
bounds the rod jerk, the jerk both ways too, its derivative the rod snap (d4L/dr4, by
fourth-order jets and the motion's own fourth derivative).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from planning.kinematics import linkage
from planning.kinematics.cylinders import length_jets
from planning.kinematics.jet import Jet
from planning.machine.model import Machine
from planning.planners.problem import CylinderPeaks
from planning.trajectory import PlanMotion

Evaluate = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
"""r (N,) -> (signals (N, K), their derivatives with respect to r (N, K)): their signs bracket a
maximum, their size bounds what a bracket can reach (``peaks_of``), so they must be taken along r
itself, not along another variable such as time."""


@dataclass(frozen=True)
class Peaks:
    """The largest value of each of K signals (``value`` (K,)) and where it is (``at`` (K,)), and
    the largest per piece (``per_piece`` (P, K))."""

    value: np.ndarray
    at: np.ndarray
    per_piece: np.ndarray


def piece_grid(edges, points: int) -> np.ndarray:
    """(P, points) values of r: ``points`` evenly spaced in each piece [edges[i], edges[i+1]], its
    ends moved one float inside it (so that a law evaluates the piece's own side of a switch)."""
    edges = np.asarray(edges, dtype=float)
    low, high = edges[:-1], edges[1:]
    grid = low[:, None] + (high - low)[:, None] * np.linspace(0.0, 1.0, points)
    grid[:, 0] = np.minimum(np.nextafter(low, high), high)
    grid[:, -1] = np.maximum(np.nextafter(high, low), low)
    return grid


PEAK_TOLERANCE = 1e-15
"""Relative rise left above a refined maximum at which its search stops (``peaks_of``)."""
MAX_STEPS = 60
"""Steps of one maximum's search at most; from the ``BISECT_AFTER``-th on, halvings of its
bracket (a bracket across a point where the derivative is not smooth, e.g. a knot of a law the
caller did not split at, converges that way too)."""
BISECT_AFTER = 8


def peaks_of(evaluate: Evaluate, edges, points: int, floor=None, grid=None,
             floor_only: bool = False) -> Peaks:
    """Exact maxima of ``evaluate``'s signals over [edges[0], edges[-1]].

    ``points`` (>= 2) grid points per piece, its ends one float inside it. Every local maximum
    inside a piece (a bracket of grid points where the derivative goes from + to -, the last
    one ending at the piece's end) that could reach the signal's largest grid value, or
    ``floor`` (K,) when given (e.g. a limit, to find every place that exceeds it), is refined
    until what it can still rise is below ``PEAK_TOLERANCE`` of it: each step to the maximum of
    the cubic through the bracket's ends (values and slopes), keeping the bracket; the rise
    left is estimated from the derivative at the new point and the bracket's curvature
    (quadratic near a smooth maximum). ``grid``: the caller's own (r (P, n), values (P, n, K),
    slopes (P, n, K)) instead of ``edges`` and ``points`` (one-sided values at the pieces'
    ends); ``evaluate`` then only refines. ``floor_only``: only maxima that could reach
    ``floor`` are refined, the others' values are the grid's (for a caller that asks only
    whether a signal exceeds its floor, and where).
    """
    if grid is None:
        edges = np.asarray(edges, dtype=float)
        keep = np.diff(edges) > 0
        edges = np.concatenate([edges[:-1][keep], edges[-1:]])
        grid = piece_grid(edges, points)
        pieces = grid.shape[0]
        values, slopes = evaluate(grid.ravel())
        k = values.shape[1]
        values = values.reshape(pieces, points, k)
        slopes = slopes.reshape(pieces, points, k)
    else:
        grid, values, slopes = grid
        k = values.shape[2]
    flat = values.reshape(-1, k)
    best = flat.max(axis=0)
    at = grid.ravel()[flat.argmax(axis=0)]
    per_piece = values.max(axis=1)

    # Brackets [grid i, grid i+1] inside a piece where the derivative goes from + to -.
    left, right = slopes[:, :-1], slopes[:, 1:]
    rising = (left > 0) & (right <= 0)
    target = best if floor is None else np.asarray(floor, dtype=float) if floor_only else \
        np.minimum(best, np.asarray(floor, dtype=float))
    p, i, signal = np.nonzero(rising & (_reach(values[:, :-1], values[:, 1:], left, right,
                                               np.diff(grid, axis=1)[:, :, None])
                                        >= target - 1e-12 * np.abs(target)))
    low, high = grid[p, i], grid[p, i + 1]
    v_low, v_high = values[p, i, signal], values[p, i + 1, signal]
    d_low, d_high = left[p, i, signal], right[p, i, signal]
    for step in range(MAX_STEPS):
        if p.size == 0:
            break
        width = high - low
        t = 0.5 if step >= BISECT_AFTER else _hermite_maximum(v_low, v_high, d_low * width,
                                                              d_high * width)
        r = np.clip(low + width * t, low, high)
        found, slope = evaluate(r)
        candidates = np.arange(p.size)
        value, slope = found[candidates, signal], slope[candidates, signal]
        np.maximum.at(per_piece, (p, signal), value)
        better = value > best[signal]
        if better.any():
            for c in np.nonzero(better)[0]:      # few: only where a refined peak beats the grid
                if value[c] > best[signal[c]]:
                    best[signal[c]], at[signal[c]] = value[c], r[c]
        ahead = slope > 0                        # the root lies above r
        low, v_low, d_low = (np.where(ahead, r, low), np.where(ahead, value, v_low),
                             np.where(ahead, slope, d_low))
        high, v_high, d_high = (np.where(ahead, high, r), np.where(ahead, v_high, value),
                                np.where(ahead, d_high, slope))
        # the rise left above r: slope^2 / (2 curvature), the bracket's curvature
        with np.errstate(divide="ignore", invalid="ignore"):
            rise = slope * slope * (high - low) / (2.0 * (d_low - d_high))
        scale = np.maximum(np.abs(value), np.abs(best[signal]))
        open_ = ((rise > PEAK_TOLERANCE * scale) & (slope != 0.0)
                 & (high - low > 4.0 * np.spacing(np.abs(r)))
                 & (_reach(v_low, v_high, d_low, d_high, high - low)
                    >= target[signal] - 1e-12 * np.abs(target[signal])))
        p, signal = p[open_], signal[open_]
        low, high, v_low, v_high = low[open_], high[open_], v_low[open_], v_high[open_]
        d_low, d_high = d_low[open_], d_high[open_]
    return Peaks(best, at, per_piece)


def _reach(v_low, v_high, d_low, d_high, width):
    """How high a smooth signal can rise over a bracket with these values and slopes at its
    ends: the higher end plus half the width times the steeper slope (a quadratic's)."""
    return np.maximum(v_low, v_high) + 0.5 * width * np.maximum(d_low, -d_high)


def _hermite_maximum(v0, v1, m0, m1) -> np.ndarray:
    """Where in [0, 1] the cubic with values ``v0``, ``v1`` and slopes ``m0`` > 0 >= ``m1`` at
    0 and 1 has its maximum: the root of its derivative, a quadratic A t^2 + B t + C whose
    sign changes there (the secant's t = m0 / (m0 - m1) where the quadratic is degenerate).
    Its error in t is of the order of h^3 for a grid step h, the secant's of h^2."""
    a = 6.0 * (v0 - v1) + 3.0 * (m0 + m1)
    b = 6.0 * (v1 - v0) - 4.0 * m0 - 2.0 * m1
    secant = m0 / (m0 - m1)
    with np.errstate(invalid="ignore", divide="ignore"):
        q = -0.5 * (b + np.copysign(np.sqrt(np.maximum(b * b - 4.0 * a * m0, 0.0)), b))
        roots = np.stack([q / a, m0 / q])
    inside = (roots >= 0.0) & (roots <= 1.0)
    t = np.where(inside[0], roots[0], np.where(inside[1], roots[1], secant))
    return np.where(np.isfinite(t), t, secant)


def rod_coefficients(machine: Machine, q, q1, q2, q3, q4=None):
    """(c1, c2, c3): dL/dr, d2L/dr2, d3L/dr3 of every cylinder along a curve q(r), (N, 3) each,
    from the curve's (q, dq/dr, d2q/dr2, d3q/dr3) (N, 3) each, by exact jets of the linkage; with
    ``q4`` (d4q/dr4) also c4 = d4L/dr4 (fourth-order jets)."""
    if q4 is None:          # third order: the linkage's jets replayed compiled
        jets = length_jets(machine, q, order=3)
        first, second, third = (np.ascontiguousarray(jets[:, part].T) for part in (1, 2, 3))
        return (first * q1, second * q1**2 + first * q2,
                third * q1**3 + 3.0 * second * q1 * q2 + first * q3)
    k = machine.linkage_constants
    jets = [f(k, Jet.variable(q[:, j], order=4))
            for j, f in enumerate(linkage.LENGTH_FUNCTIONS)]
    first = np.stack([jet.d1 for jet in jets], axis=-1)
    second = np.stack([jet.d2 for jet in jets], axis=-1)
    third = np.stack([jet.d3 for jet in jets], axis=-1)
    found = (first * q1, second * q1**2 + first * q2,
             third * q1**3 + 3.0 * second * q1 * q2 + first * q3)
    fourth = np.stack([jet.d4 for jet in jets], axis=-1)
    return found + (fourth * q1**4 + 6.0 * third * q1**2 * q2
                    + second * (3.0 * q2**2 + 4.0 * q1 * q3) + first * q4,)


def rod_motion(c1, c2, c3, rd, rdd, rddd):
    """Rod velocity, acceleration and jerk (N, 3) each from rod coefficients along r and the rate
    r' (N,), r'' and r''' (N,)."""
    rd, rdd, rddd = (np.asarray(x, dtype=float)[:, None] for x in (rd, rdd, rddd))
    return (c1 * rd, c2 * rd**2 + c1 * rdd,
            c3 * rd**3 + 3.0 * c2 * rd * rdd + c1 * rddd)


FLOW_BRANCHES = np.array([[(k >> j) & 1 for j in range(3)] for k in range(8)], dtype=bool)
"""(8, 3) every choice of direction for the three rods (True: extending, the piston area).
The pump flow sum_j max(A_piston,j v_j, -A_annulus,j v_j) is the largest of the eight smooth
flows sum_j (A_piston,j v_j or -A_annulus,j v_j): its derivative jumps where a rod changes
direction, so its maximum is searched as theirs (``rod_signals``), each smooth."""
SEARCHED_FLOW = slice(12, 12 + len(FLOW_BRANCHES))
"""Where the branches of the pump flow are among the searched rod signals."""


def rod_signals(machine: Machine, velocity, acceleration, jerk, snap=None):
    """(signals (N, 20), time derivatives (N, 20)), each smooth wherever the motion is: rod
    velocity (3), -velocity (3), acceleration (3), -acceleration (3) and the pump flow's eight
    branches (``FLOW_BRANCHES``: piston area x extend speed or annulus area x retract speed per
    rod, summed); with the rod ``snap`` (N, 3) also jerk (3) and -jerk (3) (N, 26 each). Their
    maxima are reported as 13 (19) signals, the flow the largest branch's (``reported``)."""
    pistons = np.array([c.piston_area for c in machine.cylinders])
    annuli = np.array([c.annulus_area for c in machine.cylinders])
    area = np.where(FLOW_BRANCHES, pistons, -annuli).T          # (3, 8)
    flow, flow_rate = velocity @ area, acceleration @ area
    signals = np.concatenate([velocity, -velocity, acceleration, -acceleration, flow], axis=1)
    slopes = np.concatenate([acceleration, -acceleration, jerk, -jerk, flow_rate], axis=1)
    if snap is None:
        return signals, slopes
    return (np.concatenate([signals, jerk, -jerk], axis=1),
            np.concatenate([slopes, snap, -snap], axis=1))


def searched_floor(floor) -> np.ndarray:
    """A floor of the 13 (19) reported rod signals for the searched ones (``rod_signals``): the
    flow's for each of its branches."""
    floor = np.asarray(floor, dtype=float)
    return np.concatenate([floor[:12], np.repeat(floor[12:13], len(FLOW_BRANCHES)),
                           floor[13:]])


def reported(peaks: Peaks) -> Peaks:
    """The searched rod signals' ``Peaks`` (``rod_signals``, and any after them) as the 13 (19)
    reported: the pump flow's the largest of its branches'."""
    branch = SEARCHED_FLOW.start + np.argmax(peaks.value[SEARCHED_FLOW])
    keep = np.r_[0:12, branch, SEARCHED_FLOW.stop:peaks.value.size]
    per_piece = peaks.per_piece[:, keep]
    per_piece[:, 12] = peaks.per_piece[:, SEARCHED_FLOW].max(axis=1)
    return Peaks(peaks.value[keep], peaks.at[keep], per_piece)


def cylinder_peaks(signal_peaks: np.ndarray) -> CylinderPeaks:
    """``CylinderPeaks`` from the 13 maxima of ``rod_signals`` (19 with the rod jerk)."""
    v = signal_peaks
    extend, retract = np.maximum(v[0:3], 0.0), np.maximum(v[3:6], 0.0)
    jerk = None if v.size < 19 else np.maximum(np.maximum(v[13:16], v[16:19]), 0.0)
    return CylinderPeaks(np.maximum(extend, retract), np.maximum(v[6:9], v[9:12]), extend,
                         retract, float(max(v[12], 0.0)), jerk)


@dataclass(frozen=True)
class MotionPeaks:
    """The exact peaks of a ``PlanMotion``: ``rods`` (speeds by direction, accelerations, pump
    flow, and the rod jerk when asked for), ``signals`` the 13 (19) rod signals' ``Peaks``
    (``rod_signals``; ``per_piece`` one row per smooth piece between knots, in order), and with
    ``joints`` asked for, each joint's highest and lowest angle (rad, (3,)) and when (s, from the
    motion's start)."""

    rods: CylinderPeaks
    signals: Peaks
    highest: np.ndarray | None = None
    lowest: np.ndarray | None = None
    t_highest: np.ndarray | None = None
    t_lowest: np.ndarray | None = None


def motion_peaks(machine: Machine, motion: PlanMotion, points: int, floor=None,
                 joints: bool = False, jerk: bool = False) -> MotionPeaks:
    """The exact maxima of the rod signals (``rod_signals``) of ``motion``, and with ``joints``
    its joint-range extrema: each piece of the motion searched between its own knots in its own
    time (``points`` per smooth interval; ``floor``: see ``peaks_of``), with the
    signals' time derivatives from the motion's own jerks (rod jerk from third-order jets). With
    ``jerk`` the rod jerk is searched too, its derivative from fourth-order jets and the motion's
    fourth derivative (each piece's ``with_snap(t)``: q and its first four time derivatives). The one-sided
    values at a knot are the piece's own: its pieces evaluate their laws in their own time, so a
    time one float inside a knot stays on its side. A piece that knows its rod signals at its
    knots without a jet pass gives them (``rod_grid(machine)``: the grid of ``peaks_of``,
    TOPP-RA's from the path's kept coefficients); only refinements evaluate it."""
    rods = 19 if jerk else 13
    if floor is not None:       # the rod jerk and the joint extrema: no floor
        floor = searched_floor(np.concatenate([np.asarray(floor, dtype=float),
                                               np.full(rods - 13 + (6 if joints else 0),
                                                       np.inf)]))
    found = []
    for start, piece, knots in zip(motion.starts, motion.pieces, motion.knots):
        def evaluate(t, piece=piece):
            states = piece.with_snap(t) if jerk else piece(t)
            q, qd = states[0], states[1]
            signals, slopes = rod_signals(machine, *rod_coefficients(machine, *states))
            if not joints:
                return signals, slopes
            return (np.concatenate([signals, q, -q], axis=1),
                    np.concatenate([slopes, qd, -qd], axis=1))

        rod_grid = getattr(piece, "rod_grid", None)
        grid = rod_grid(machine) if rod_grid is not None and not (joints or jerk) else None
        piece_peaks = peaks_of(evaluate, knots, points, floor, grid=grid)
        found.append(Peaks(piece_peaks.value, piece_peaks.at + start, piece_peaks.per_piece))
    if len(found) == 1:
        best = found[0]
    else:
        values = np.stack([f.value for f in found])
        which = values.argmax(axis=0)
        best = Peaks(values.max(axis=0), np.stack([f.at for f in found])[which, np.arange(
            values.shape[1])], np.concatenate([f.per_piece for f in found]))
    best = reported(best)
    signals = Peaks(best.value[:rods], best.at[:rods], best.per_piece[:, :rods])
    if not joints:
        return MotionPeaks(cylinder_peaks(signals.value), signals)
    highest, lowest = slice(rods, rods + 3), slice(rods + 3, rods + 6)
    return MotionPeaks(cylinder_peaks(signals.value), signals, best.value[highest],
                       -best.value[lowest], best.at[highest], best.at[lowest])
