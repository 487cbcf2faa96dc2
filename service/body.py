"""JSON request bodies: the media type checked first, then parsed and validated where it cannot
stall the event loop.

pydantic's parser holds the GIL for a whole body (a 2 MB body: about 0.1 s), so parsing in a
thread of the web process stalls ``/healthz`` as much as parsing on the event loop does. A body of
at most ``LARGE_BODY_BYTES`` (a few milliseconds at most, error included) is therefore parsed and
validated on the event loop; a larger one, to a route marked with ``large_bodies``, goes as bytes
to a worker process (``service/execution.py``), which validates it and does the route's work
there: the web process never parses it. Either way it is one pass of pydantic's JSON mode (in
Rust, strict numbers, no NaN), and a refusal is the same answer (``InvalidBody``).

What a body must be, in the order it is checked:

- ``Content-Type: application/json`` (or ``+json``), else 415 ``unsupported_media_type``;
- no ``Content-Encoding`` (or ``identity``): a gzip body is 415 too;
- UTF-8 JSON, nested at most 200 deep (pydantic's parser), else 422 ``invalid_request`` on the
  field ``body`` with the line and column;
- the schema, else 422 ``invalid_request`` naming the field;
- each key once in its object, else 422 ``invalid_request`` naming it (pydantic and orjson keep
  the last silently; ``repeated_key``).
"""

from __future__ import annotations

import json
import re
from typing import Any, Callable

from fastapi import Request
from fastapi.responses import Response
from fastapi.routing import APIRoute
from pydantic import BaseModel, ValidationError

from planning.errors import InvalidProblem
from service.errors import validation_error_body
from service.refusals import InvalidBody, UnsupportedMediaType

JSON_MEDIA = re.compile(r"^\s*application/([a-z0-9.+-]*\+)?json\s*(;.*)?$", re.IGNORECASE)
UNPARSED = frozenset({"json_invalid", "json_type", "string_unicode"})
"""pydantic error types that mean the body is not readable JSON at all."""
MAX_NESTING = 200
"""Levels of arrays and objects inside the body's outermost value that pydantic's JSON parser
reads (its recursion limit); deeper is a 422 naming it."""

STRINGS = re.compile(rb'"([^"]*)"(\s*:)?')
"""A JSON string and, when it is a key, the colon after it: in a body without a backslash no
string holds a quote, so matched in order from the start these are its strings exactly."""

LARGE_BODY_BYTES = 32_000
"""Bytes: a larger body is parsed in a worker process. At this size the slowest refusal (a long
list of wrong items, its error named and echoed) takes about 2 ms to parse and answer, so eight
at once hold the event loop under 20 ms (``python -m benchmarks.hostile --only bodies``)."""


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
    ``InvalidBody`` (its 422 answer naming the field) when it breaks the schema."""
    try:
        valid = model.model_validate_json(body)
    except ValidationError as error:
        errors = error.errors(include_url=False)
        if errors and errors[0]["type"] in UNPARSED:
            reason = errors[0].get("ctx", {}).get("error") or errors[0]["msg"]
            nested = "recursion limit" in str(reason)
            raise InvalidProblem(f"the body is not readable JSON: {reason}"
                                 + (f" (at most {MAX_NESTING} levels of nesting inside the body)"
                                    if nested else ""), field="body", value=reason,
                                 limit=MAX_NESTING if nested else None) from None
        try:
            data: Any = json.loads(body)   # only to name the fields as the client wrote them
        except (ValueError, RecursionError):
            data = None
        raise InvalidBody(validation_error_body(
            [{**item, "loc": ("body", *item["loc"])} for item in errors], data, model)) from None
    repeated = repeated_key(body)
    if repeated is not None:
        field, key = repeated
        raise InvalidProblem(f"{field}: the key {key!r} appears twice in one object (each key "
                             "may appear once: which one counts is not defined)", field=field,
                             value=key, limit="each key once per object")
    return valid


class _Repeated(dict):
    """An object of a parsed body in which ``key`` appeared more than once."""
    key: str


def _keep_pairs(pairs: list) -> dict:
    """``json.loads``'s object hook: the object, a ``_Repeated`` when a key repeats."""
    obj = dict(pairs)
    if len(obj) == len(pairs):
        return obj
    obj, seen = _Repeated(obj), set()
    for key, _value in pairs:
        if key in seen:
            obj.key = key
            return obj
        seen.add(key)


def _first_repeated(node: Any, parts: list) -> tuple[str, str] | None:
    if isinstance(node, _Repeated):
        return ".".join(parts + [node.key]), node.key
    children = (node.items() if isinstance(node, dict) else
                enumerate(node) if isinstance(node, list) else ())
    for part, child in children:
        if isinstance(child, (dict, list)):
            found = _first_repeated(child, parts + [str(part)])
            if found is not None:
                return found
    return None


def repeated_key(body: bytes) -> tuple[str, str] | None:
    """(dotted field, key) of the first key that appears twice in one object of ``body``
    (valid JSON), or None. Cheap in the usual case: when the body has no backslash and no key
    appears twice anywhere in it, a scan of its strings (``STRINGS``, ~1 ms per MB) says so; only
    otherwise is it parsed again, keeping each object's pairs (a valid body's objects are few:
    the schema bounds them)."""
    if b"\\" not in body:
        keys = [text for text, colon in STRINGS.findall(body) if colon]
        if len(set(keys)) == len(keys):
            return None
    try:
        return _first_repeated(json.loads(body, object_pairs_hook=_keep_pairs), [])
    except (ValueError, RecursionError):
        return None


LargeBodyWork = Callable[..., tuple[bytes, str]]
"""``work(settings, body bytes, Accept header or None, seconds left of the budget)`` ->
(answer bytes, media type), run in a worker process: validates the body (``validated``) and does
what the route does with it."""


def large_bodies(operation: str, budget: str, work: LargeBodyWork):
    """Mark a route of ``BodyRoute``: a body over ``LARGE_BODY_BYTES`` is answered by ``work`` in
    a worker process, within the settings' ``budget`` (a field name, s); ``operation`` names it
    in the metrics."""
    def mark(endpoint):
        endpoint.large_body_work = (operation, budget, work)
        return endpoint
    return mark


class BodyRoute(APIRoute):
    """An API route whose JSON body is checked, parsed and validated as described above."""

    def get_route_handler(self):
        handler = super().get_route_handler()
        model = getattr(self.body_field, "field_info", None)
        model = getattr(model, "annotation", None)
        if not (isinstance(model, type) and issubclass(model, BaseModel)):
            return handler
        large = getattr(self.endpoint, "large_body_work", None)

        async def parse_then_handle(request: Request):
            check_media(request)
            body = await request.body()
            if large is not None and len(body) > LARGE_BODY_BYTES:
                return await _answered_in_worker(request, body, *large)
            # FastAPI reads ``request.json()``, which returns this when set: the validated model,
            # which its own validation passes through as it is.
            request._json = validated(model, body)
            return await handler(request)

        return parse_then_handle


async def _answered_in_worker(request: Request, body: bytes, operation: str, budget: str,
                              work: LargeBodyWork) -> Response:
    settings = request.app.state.settings
    content, media_type = await request.app.state.executor.run_in_process(
        operation, "large_body", getattr(settings, budget), work, settings, body,
        request.headers.get("accept"), arrived=getattr(request.state, "arrived", None))
    return Response(content, media_type=media_type)
