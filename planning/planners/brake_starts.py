"""LSPB's moving-start search, compiled (numba): for each end x of the first phase, the latest
brake start on the path's grid from which the cruise and the brake to rest keep every row
(``lspb._moving_search``). In numpy that was a (blend ends x grid points) table of booleans a
few times over, about 5 ms a replan; a loop that stops at the first broken cruise point costs
a fraction of it.

In its own file because numba caches a compiled function keyed on its source file (as
``forward_pass.py``). Compiled when imported (an explicit signature): from numba's disk cache in
a fraction of a second, or compiled once.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit("int64[:](int64[:], float64[:], float64[:], float64[:], float64[:], float64[:])",
      cache=True)
def latest_brake_starts(ends, v2, reach_low, reach_high, cruise_low, cruise_high):
    """(K,) for each of K first-phase ends: the last grid index j >= ``ends[k]`` before the
    first one whose cruise range [``cruise_low``, ``cruise_high``] misses ``v2[k]`` (the squared
    cruise rate) with ``v2[k]`` in the brake's [``reach_low[j]``, ``reach_high[j]``]; -1 where
    there is none. The grid's (N,) arrays; a comparison with NaN fails, as numpy's does."""
    latest = np.full(ends.size, -1, dtype=np.int64)
    for k in range(ends.size):
        v = v2[k]
        for j in range(ends[k], reach_low.size):
            if cruise_high[j] < v or cruise_low[j] > v:
                break
            if reach_high[j] >= v and reach_low[j] <= v:
                latest[k] = j
    return latest
