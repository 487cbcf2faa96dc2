"""TOPP-RA's greedy forward pass, compiled (numba): from x = s'^2 at the start, the largest
s'' = u at each grid step that the rows ``u <= ceiling - slope x`` and the next controllable set
allow. A step is a few dozen float operations, which numpy's per-call cost (or Python's) would
dwarf: about 1 ms per plan in numpy, 20 us compiled.

In its own file because numba caches a compiled function keyed on its source file: an edit to
``time_optimal.py`` does not recompile it. Compiled when imported (an explicit signature), so
that no request pays for it: from numba's disk cache in a fraction of a second, or compiled once.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit("float64[:](float64[:], float64[:, :], float64[:, :], float64[:], float64[:], float64)",
      cache=True)
def greedy_steps(steps, ceiling, slope, top, bottom, x_start):
    """x (N,) at the grid points: x[0] = min(x_start, top[0]), then each step's largest
    u = min(ceiling[i] - slope[i] x[i], (top[i+1] - x[i]) / steps[i]) and
    x[i+1] = x[i] + steps[i] u clamped to [max(bottom[i+1], 0), top[i+1]]; ``steps`` (N-1,)
    twice the grid spacing, ``ceiling``, ``slope`` (N, R) (inf, 0 for rows that do not bound
    u from above)."""
    x = np.empty(top.size)
    x[0] = min(x_start, top[0])
    for i in range(top.size - 1):
        u = (top[i + 1] - x[i]) / steps[i]
        for r in range(ceiling.shape[1]):
            u = min(u, ceiling[i, r] - slope[i, r] * x[i])
        x[i + 1] = min(max(x[i] + steps[i] * u, bottom[i + 1], 0.0), top[i + 1])
    return x
