"""One error format for the whole API, and the one place that maps errors to status codes."""

from __future__ import annotations

import logging
import math
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from application.fields import bound_of, field_of
from application.scenarios import UnknownScenario
from planning import errors as planning_errors
from service.execution import Overloaded, WorkerLost
from service.refusals import InvalidBody, ServiceError, UnsupportedMediaType
from service.responses import NotAcceptable

log = logging.getLogger("backhoe.service")

STATUS = {
    planning_errors.UnknownMachine: (404, "unknown_machine"),
    UnknownScenario: (404, "unknown_scenario"),
    planning_errors.NotFound: (404, "not_found"),
    planning_errors.InvalidModel: (503, "invalid_model"),
    planning_errors.InvalidProblem: (422, "invalid_request"),
    planning_errors.Unreachable: (422, "unreachable"),
    planning_errors.Infeasible: (422, "infeasible"),
    planning_errors.SolverFailed: (422, "solver_failed"),
    planning_errors.BudgetExceeded: (503, "budget_exceeded"),
    WorkerLost: (503, "worker_lost"),
    Overloaded: (503, "overloaded"),
    NotAcceptable: (406, "not_acceptable"),
    UnsupportedMediaType: (415, "unsupported_media_type"),
}
"""Error class (the library's, or the service's own) -> (HTTP status, error code)."""



ECHO_CHARS = 200
"""Longest echo of a request value in an error, characters of its JSON text (longer ones are cut
to a string ending in ``...``): an error never grows with the body that caused it."""
LIMIT_CHARS = 1000
"""Longest limit in an error, characters of its JSON text: a limit comes from the schema or the
planner, never from the body (the field names a schema has there fit whole)."""
MESSAGE_CHARS = 1000
"""Longest error message, characters."""
MOST_DETAILS = 20
"""Most entries of ``details`` (the message counts the rest)."""


def safe_text(text: str, limit: int = MESSAGE_CHARS) -> str:
    """``text`` cut to ``limit`` characters, encodable as UTF-8: a lone surrogate (which JSON
    cannot carry in UTF-8) becomes its ``\\udXXX`` escape."""
    if len(text) > limit:
        text = text[:limit - 3] + "..."
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        text = text.encode("utf-8", "backslashreplace").decode("utf-8")
    return text


def _pieces(value: Any):
    """The JSON text of ``value`` piece by piece (lazily, so a long value costs only the pieces
    read); what JSON cannot hold (NaN, arrays, other objects) as JSON-safe stand-ins."""
    if isinstance(value, str):
        yield '"' + value + '"'
    elif value is None or isinstance(value, bool):
        yield {None: "null", True: "true", False: "false"}[value]
    elif isinstance(value, int):
        yield str(value) if abs(value) < 10 ** 30 else "1e30+"
    elif isinstance(value, float):
        yield repr(value) if math.isfinite(value) else f'"{value}"'
    elif isinstance(value, dict):
        yield "{"
        for i, (key, item) in enumerate(value.items()):
            yield (", " if i else "") + f'"{key}": '
            yield from _pieces(item)
        yield "}"
    elif isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
        yield "["
        for i, item in enumerate(value):
            if i:
                yield ", "
            yield from _pieces(item.item() if hasattr(item, "item") else item)
        yield "]"
    elif isinstance(value, (bytes, bytearray)):
        yield '"' + bytes(value[:ECHO_CHARS]).decode("utf-8", "replace") + '"'
    else:
        yield '"' + str(value)[:ECHO_CHARS] + '"'


def echo(value: Any, limit: int = ECHO_CHARS) -> Any:
    """A request value as an error may carry it: itself when its JSON text fits in ``limit``
    characters (NaN and infinities as strings, arrays as lists), else the first ``limit``
    characters of that text, ending in ``...``. Cost bounded by ``limit``, not by the value."""
    if isinstance(value, str):
        return safe_text(value, limit)
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if value is None or isinstance(value, (bool, int, float)) and abs(value) < 10 ** 30:
        return value
    text, size = [], 0
    for piece in _pieces(value):
        text.append(piece)
        size += len(piece)
        if size > limit:
            return safe_text("".join(text)[:limit - 3] + "...", limit)
    return _json_safe(value)


def _json_safe(value: Any) -> Any:
    """A small value as JSON can carry it: NaN and infinities become strings, arrays lists."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, dict):
        return {safe_text(str(k), ECHO_CHARS): _json_safe(v) for k, v in value.items()}
    if hasattr(value, "tolist"):
        return _json_safe(value.tolist())
    if isinstance(value, str):
        return safe_text(value, ECHO_CHARS)
    if isinstance(value, (int, float, bool)) or value is None:
        return value
    return safe_text(str(value), ECHO_CHARS)


def error_body(code: str, message: str, field: str | None = None, value: Any = None,
               limit: Any = None, details: list | None = None) -> dict:
    return {"error": {"code": code, "message": safe_text(message),
                      "field": None if field is None else safe_text(field, ECHO_CHARS),
                      "value": echo(value), "limit": echo(limit, LIMIT_CHARS),
                      "details": details or []}}


def _status_of(exc: planning_errors.PlanningError | ServiceError) -> tuple[int, str]:
    for cls in type(exc).__mro__:
        if cls in STATUS:
            return STATUS[cls]
    return 422, "planning_error"


async def _planning_error(_request: Request,
                          exc: planning_errors.PlanningError | ServiceError) -> JSONResponse:
    status, code = _status_of(exc)
    retry = getattr(exc, "retry_after_s", None)
    return JSONResponse(error_body(code, exc.message, exc.field, exc.value, exc.limit,
                                   _json_safe(getattr(exc, "details", None))),
                        status_code=status,
                        headers=None if retry is None else {"Retry-After": str(retry)})



def validation_error_body(errors: list[dict], body: Any, model=None) -> dict:
    """The error format of pydantic's ``errors`` (FastAPI's, locations under ``body``);
    ``model``: the schema validated, for the limits its errors' contexts do not carry."""
    details = [{"field": safe_text(field_of(item, body), ECHO_CHARS),
                "message": safe_text(item.get("msg", "")), "value": echo(item.get("input")),
                "limit": echo(bound_of(item, model), LIMIT_CHARS)}
               for item in errors[:MOST_DETAILS]]
    first = details[0] if details else {"field": None, "message": "invalid request", "value": None,
                                        "limit": None}
    message = f"{first['field'] or 'request'}: {first['message']}"
    if len(errors) > 1:
        message += f" (and {len(errors) - 1} more)"
    return error_body("invalid_request", message, first["field"], first["value"], first["limit"],
                      details=details)


async def _validation_error(_request: Request, exc: RequestValidationError) -> JSONResponse:
    return JSONResponse(validation_error_body(list(exc.errors()), exc.body), status_code=422)


async def _invalid_body(_request: Request, exc: InvalidBody) -> JSONResponse:
    return JSONResponse(exc.payload, status_code=422)


async def _http_error(_request: Request, exc: StarletteHTTPException) -> JSONResponse:
    code = {404: "not_found", 405: "method_not_allowed"}.get(exc.status_code, "http_error")
    return JSONResponse(error_body(code, str(exc.detail)), status_code=exc.status_code,
                        headers=getattr(exc, "headers", None))


async def _unexpected(_request: Request, exc: Exception) -> JSONResponse:
    log.exception("unexpected error", exc_info=exc)
    return JSONResponse(error_body("internal_error", "internal error; it has been logged"),
                        status_code=500)


def install_error_handlers(app: FastAPI) -> None:
    """Route every error through the one format above."""
    app.add_exception_handler(planning_errors.PlanningError, _planning_error)
    app.add_exception_handler(ServiceError, _planning_error)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(InvalidBody, _invalid_body)
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_exception_handler(Exception, _unexpected)
