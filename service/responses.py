"""A JSON response that serialises numpy arrays directly (orjson), for large sampled plans.

The route still declares its pydantic response model, so the schema lives in OpenAPI; the tests
validate real responses against that model. ``benchmarks/serialization.py`` measures why.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import orjson
from fastapi.responses import Response


def columns(array) -> list[np.ndarray]:
    """The columns of a time-major (N, k) array, each contiguous (as orjson needs numpy arrays)."""
    array = np.asarray(array)
    return [np.ascontiguousarray(array[:, j]) for j in range(array.shape[1])]


class NumpyJSONResponse(Response):
    media_type = "application/json"

    def render(self, content: Any) -> bytes:
        return orjson.dumps(content, option=orjson.OPT_SERIALIZE_NUMPY)
