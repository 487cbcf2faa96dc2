"""Numpy arrays on the wire: columns of time-major arrays, and JSON written from numpy directly
(orjson; ``benchmarks/serialization.py`` measures why)."""

from __future__ import annotations

import numpy as np
import orjson


def columns(array) -> list[np.ndarray]:
    """The columns of a time-major (N, k) array, each contiguous (as orjson needs numpy arrays)."""
    array = np.asarray(array)
    return [np.ascontiguousarray(array[:, j]) for j in range(array.shape[1])]


def json_bytes(payload) -> bytes:
    """``payload`` as JSON, numpy arrays serialised directly."""
    return orjson.dumps(payload, option=orjson.OPT_SERIALIZE_NUMPY)
