"""Answer media: JSON serialised from numpy directly (orjson), and Accept negotiation of JSON
against CSV.

Routes still declare their pydantic response models, so the schema lives in OpenAPI; the tests
validate real responses against those models. ``benchmarks/serialization.py`` measures why orjson.
"""

from __future__ import annotations

import math
from typing import Any

from fastapi.responses import Response

from application.encoding import json_bytes
from service.refusals import ServiceError


class NumpyJSONResponse(Response):
    media_type = "application/json"

    def render(self, content: Any) -> bytes:
        return json_bytes(content)


class NotAcceptable(ServiceError):
    """The Accept header admits none of the media types an endpoint can answer."""


MEDIA_TYPES = {"json": "application/json", "csv": "text/csv"}
"""What /plan and /simulate answer: short name -> media type."""


def _quality(media_type: str, ranges: list[tuple[str, float]]) -> float:
    """q of the most specific Accept range matching ``media_type`` (0 when none does)."""
    kind = media_type.split("/")[0]
    best, rank = 0.0, -1
    for pattern, q in ranges:
        specificity = (2 if pattern == media_type else 1 if pattern == f"{kind}/*"
                       else 0 if pattern == "*/*" else -1)
        if specificity > rank:
            best, rank = q, specificity
    return best if rank >= 0 else 0.0


def _ranges(accept: str) -> list[tuple[str, float]]:
    """(media range, q) of an Accept header; ranges with an unreadable q are skipped, q is
    clamped to [0, 1]."""
    ranges = []
    for part in accept.split(","):
        media, *params = [p.strip() for p in part.split(";")]
        q = 1.0
        for param in params:
            name, _, value = (item.strip() for item in param.partition("="))
            if name.lower() == "q":
                try:
                    q = float(value)
                except ValueError:
                    q = math.nan
        if media and math.isfinite(q):
            ranges.append((media.lower(), min(max(q, 0.0), 1.0)))
    return ranges


def negotiate(accept: str | None) -> str:
    """``json`` or ``csv`` for an Accept header (RFC 9110 ranges and q values; JSON on a tie, or
    when the header is absent or holds no readable range). Raises ``NotAcceptable`` when neither
    is acceptable."""
    ranges = _ranges(accept or "")
    if not ranges:
        return "json"
    scores = {name: _quality(media, ranges) for name, media in MEDIA_TYPES.items()}
    if max(scores.values()) <= 0:
        raise NotAcceptable(f"Accept: {accept[:200]} admits neither application/json nor "
                            "text/csv", field="Accept", value=accept[:200],
                            limit=list(MEDIA_TYPES.values()))
    return "csv" if scores["csv"] > scores["json"] else "json"
