"""JSON request bodies: the media type checked first, then parsed and validated off the event loop.

FastAPI parses and validates a body on the event loop; a 2 MB body then holds every other
request (``/healthz`` included) for tens of milliseconds, and a refused one for as long as its
error takes to build. Routes of ``BodyRoute`` parse and validate in a worker thread instead
(pydantic's JSON mode: one pass in Rust, strict numbers, no NaN) and hand FastAPI the validated
model, which it passes through without a second validation.

What a body must be, in the order it is checked:

- ``Content-Type: application/json`` (or ``+json``), else 415 ``unsupported_media_type``;
- no ``Content-Encoding`` (or ``identity``): a gzip body is 415 too;
- UTF-8 JSON, nested at most 200 deep (pydantic's parser), else 422 ``invalid_request`` on the
  field ``body`` with the line and column;
- the schema, else 422 ``invalid_request`` naming the field.
"""

from __future__ import annotations

import json
import re
from typing import Any

import anyio
from fastapi import Request
from fastapi.exceptions import RequestValidationError
from fastapi.routing import APIRoute
from pydantic import BaseModel, ValidationError

from planning.errors import InvalidProblem
from service.refusals import ServiceError

JSON_MEDIA = re.compile(r"^\s*application/([a-z0-9.+-]*\+)?json\s*(;.*)?$", re.IGNORECASE)
UNPARSED = frozenset({"json_invalid", "json_type", "string_unicode"})
"""pydantic error types that mean the body is not readable JSON at all."""


class UnsupportedMediaType(ServiceError):
    """A request body in a media type or encoding the endpoint does not read (415)."""


def check_media(request: Request) -> None:
    """``UnsupportedMediaType`` unless the body is declared as plain JSON."""
    content_type = request.headers.get("content-type")
    if content_type is None or not JSON_MEDIA.match(content_type):
        raise UnsupportedMediaType(
            f"the body must be sent with Content-Type: application/json (got "
            f"{'none' if content_type is None else repr(content_type[:100])})",
            field="Content-Type", value=content_type, limit="application/json")
    encoding = request.headers.get("content-encoding", "identity").strip().lower()
    if encoding not in ("", "identity"):
        raise UnsupportedMediaType(
            f"Content-Encoding {encoding[:100]!r} is not accepted: send the JSON uncompressed",
            field="Content-Encoding", value=encoding, limit="identity")


def validated(model: type[BaseModel], body: bytes) -> BaseModel:
    """``body`` as ``model``; ``InvalidProblem`` (field ``body``) when it is not JSON,
    ``RequestValidationError`` (FastAPI's, locations under ``body``) when it breaks the schema."""
    try:
        return model.model_validate_json(body)
    except ValidationError as error:
        errors = error.errors(include_url=False)
        if errors and errors[0]["type"] in UNPARSED:
            reason = errors[0].get("ctx", {}).get("error") or errors[0]["msg"]
            raise InvalidProblem(f"the body is not readable JSON: {reason}", field="body",
                                 value=reason) from None
        try:
            data: Any = json.loads(body)   # only to name the fields as the client wrote them
        except (ValueError, RecursionError):
            data = None
        raise RequestValidationError(
            [{**item, "loc": ("body", *item["loc"])} for item in errors], body=data) from None


class BodyRoute(APIRoute):
    """An API route whose JSON body is checked, parsed and validated as described above."""

    def get_route_handler(self):
        handler = super().get_route_handler()
        model = getattr(self.body_field, "field_info", None)
        model = getattr(model, "annotation", None)
        if not (isinstance(model, type) and issubclass(model, BaseModel)):
            return handler

        async def parse_then_handle(request: Request):
            check_media(request)
            body = await request.body()
            # FastAPI reads ``request.json()``, which returns this when set: the validated model,
            # which its own validation passes through as it is.
            request._json = await anyio.to_thread.run_sync(validated, model, body)
            return await handler(request)

        return parse_then_handle
