"""Where TOPP-RA's constant s'' per grid interval costs time, compiled (numba): on each
interval, how much the optimum, which follows the rows' bound on s'' along it, would gain in
x = s'^2 over the law (``time_optimal._gain_cuts``). A few dozen float operations per interval
and row, which numpy's per-call cost would dwarf (0.4 ms per plan on the presets in numpy).

In its own file because numba caches a compiled function keyed on its source file (see
``forward_pass.py``). Compiled when imported (an explicit signature), from numba's disk cache.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _bounds(a, b, c, x):
    """The least upper and the greatest lower bound on u of the rows ``a u + b x <= c`` (R,)."""
    up, low = np.inf, -np.inf
    for r in range(a.size):
        if a[r] > 0.0:
            up = min(up, (c[r] - b[r] * x) / a[r])
        elif a[r] < 0.0:
            low = max(low, (c[r] - b[r] * x) / a[r])
    return up, low


@njit("float64[:](float64[:], float64[:], float64[:, :], float64[:, :], float64[:, :], "
      "float64[:, :], float64[:, :], float64[:, :])", cache=True)
def relative_gains(h, x, a, b, c, am, bm, cm):
    """(N-1,) the gain in x over each interval of length ``h`` (N-1,) relative to its larger x:
    x (N,) the law's at the grid points, rows ``a u + b x <= c`` (N, R) at the points and
    (N-1, R) at the middles. On interval i the law's u is constant; at its start, middle and end
    each row with a != 0 bounds u at the law's x there, the least upper (greatest lower) bound
    binding. Accelerating on an upper bound, the optimum follows it: it gains
    2 h (Simpson mean of the three bounds - u); braking on a lower bound, 2 h (u - their mean);
    elsewhere (on a bound on x alone, or free) nothing."""
    n = x.size
    u = np.empty(n - 1)
    largest = 0.0
    for i in range(n - 1):
        u[i] = (x[i + 1] - x[i]) / (2.0 * h[i])
        largest = max(largest, abs(u[i]))
    gains = np.zeros(n - 1)
    for i in range(n - 1):
        up0, low0 = _bounds(a[i], b[i], c[i], x[i])
        up1, low1 = _bounds(am[i], bm[i], cm[i], 0.5 * (x[i] + x[i + 1]))
        up2, low2 = _bounds(a[i + 1], b[i + 1], c[i + 1], x[i + 1])
        near = 1e-6 * (abs(u[i]) + 1e-9 * largest)
        gain = 0.0
        if max(up0, up1, up2) < np.inf and u[i] >= min(up0, up1, up2) - near:
            gain = (up0 + 4.0 * up1 + up2) / 6.0 - u[i]
        elif min(low0, low1, low2) > -np.inf and u[i] <= max(low0, low1, low2) + near:
            gain = u[i] - (low0 + 4.0 * low1 + low2) / 6.0
        gains[i] = 2.0 * h[i] * max(gain, 0.0) / max(x[i], x[i + 1], 1e-300)
    return gains

