"""A JSON response that serialises numpy arrays directly (orjson), for large sampled plans.

The route still declares its pydantic response model, so the schema lives in OpenAPI; the tests
validate real responses against that model. ``benchmarks/serialization.py`` measures why.
"""

from __future__ import annotations

from typing import Any

import orjson
from fastapi.responses import Response


class NumpyJSONResponse(Response):
    media_type = "application/json"

    def render(self, content: Any) -> bytes:
        return orjson.dumps(content, option=orjson.OPT_SERIALIZE_NUMPY)
