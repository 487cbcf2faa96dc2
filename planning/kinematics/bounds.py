"""Finding the first value outside its bounds (the one an error message names)."""

from __future__ import annotations

import numpy as np


def first_outside(values, low, high, tolerance: float = 0.0) -> tuple[int, int] | None:
    """(sample, column) of the first entry of the (N, 3) ``values`` outside [low, high] widened by
    ``tolerance``, in sample order, or None when all are inside."""
    values = np.atleast_2d(np.asarray(values, dtype=float))
    bad = (values < np.asarray(low) - tolerance) | (values > np.asarray(high) + tolerance)
    if not bad.any():
        return None
    i, j = np.argwhere(bad)[0]
    return int(i), int(j)
