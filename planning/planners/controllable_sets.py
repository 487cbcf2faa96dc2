"""TOPP-RA's backward pass, compiled (numba): the controllable sets of squared path speeds.

At grid point i the set K_i is every x = s'^2 from which some u = s'' keeps the rows
``a_i u + b_i x <= c_i`` and the x bounds ``0 <= x <= x_max_i`` and reaches K_{i+1} after the
step: ``K_{i+1}.low <= x + steps_i u <= K_{i+1}.high`` (steps = twice the grid spacing). It is
the projection on x of a polygon in (u, x), found exactly: every row bounds u from above
(a > 0), from below (a < 0) or x alone (a = 0), as a linear function of x, and an x is in K_i
when every lower bound of u is below every upper bound, one linear condition on x per pair:
K_i is an interval, the intersection of those half-lines. That is what toppra's seidel
solver does with two LPs per point (the same sets, to its tolerances:
``tests/planning/test_controllable_sets.py``), but its set-up grows with the rows per point
(53 ms for the 66 rows per point of a planned load), where the pairs of a few dozen rows cost
microseconds compiled.

In its own file for numba's cache (keyed on the source file, like ``forward_pass.py``);
compiled when imported (an explicit signature), so that no request pays for it.
"""

from __future__ import annotations

import numpy as np
from numba import njit

TOLERANCE = 1e-10
"""Relative slack of a pair's condition (rows scaled to bounds of magnitude 1): a set that is
empty by less is a point (a rest end, x = 0 exactly), not infeasible."""


@njit("float64[:, :](float64[:], float64[:, :], float64[:, :], float64[:, :], float64[:], "
      "float64, float64)", cache=True)
def controllable_sets(steps, a, b, c, x_max, end_low, end_high):
    """K (N, 2): [low, high] of x at each grid point, from K_{N-1} = [end_low, end_high]
    backwards; a row of NaN where the set is empty, and NaN before it (nothing is
    controllable from there). ``a``, ``b``, ``c`` (N, R): the rows; ``x_max`` (N,)."""
    n, rows = a.shape
    sets = np.full((n, 2), np.nan)
    sets[n - 1, 0], sets[n - 1, 1] = end_low, end_high
    lower_p = np.empty(rows + 1)
    lower_q = np.empty(rows + 1)
    upper_p = np.empty(rows + 1)
    upper_q = np.empty(rows + 1)
    for i in range(n - 2, -1, -1):
        low, high = 0.0, x_max[i]
        # u >= (low_next - x) / step and u <= (high_next - x) / step: reach K_{i+1}
        lower_p[0], lower_q[0] = sets[i + 1, 0] / steps[i], -1.0 / steps[i]
        upper_p[0], upper_q[0] = sets[i + 1, 1] / steps[i], -1.0 / steps[i]
        n_low, n_up = 1, 1
        for r in range(rows):
            ar, br, cr = a[i, r], b[i, r], c[i, r]
            if ar > 0.0:
                upper_p[n_up], upper_q[n_up] = cr / ar, -br / ar
                n_up += 1
            elif ar < 0.0:
                lower_p[n_low], lower_q[n_low] = cr / ar, -br / ar
                n_low += 1
            elif br > 0.0:
                high = min(high, cr / br)
            elif br < 0.0:
                low = max(low, cr / br)
            elif cr < -TOLERANCE:
                high = -np.inf
        for j in range(n_low):
            for k in range(n_up):
                # lower_j(x) <= upper_k(x): (q_j - q_k) x <= p_k - p_j
                coefficient = lower_q[j] - upper_q[k]
                room = upper_p[k] - lower_p[j]
                slack = TOLERANCE * (1.0 + abs(upper_p[k]) + abs(lower_p[j]))
                if coefficient > 0.0:
                    high = min(high, (room + slack) / coefficient)
                elif coefficient < 0.0:
                    low = max(low, (room + slack) / coefficient)
                elif room < -slack:
                    high = -np.inf
        if not low <= high * (1.0 + TOLERANCE) + TOLERANCE:
            return sets
        sets[i, 0], sets[i, 1] = min(low, high), high
    return sets
