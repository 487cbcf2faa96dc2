"""One error format for the whole API, and the one place that maps errors to status codes."""

from __future__ import annotations

import logging
import math
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from planning import errors as planning_errors
from service.execution import WorkerLost
from service.responses import NotAcceptable
from service.scenarios import UnknownScenario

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
    NotAcceptable: (406, "not_acceptable"),
}
"""Planning error class -> (HTTP status, error code)."""



def _json_safe(value: Any) -> Any:
    """Values as JSON can carry them: NaN and infinities become strings, arrays lists."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if hasattr(value, "tolist"):
        return _json_safe(value.tolist())
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return str(value)


def error_body(code: str, message: str, field: str | None = None, value: Any = None,
               limit: Any = None, details: list | None = None) -> dict:
    return {"error": {"code": code, "message": message, "field": field,
                      "value": _json_safe(value), "limit": _json_safe(limit),
                      "details": details or []}}


def _status_of(exc: planning_errors.PlanningError) -> tuple[int, str]:
    for cls in type(exc).__mro__:
        if cls in STATUS:
            return STATUS[cls]
    return 422, "planning_error"


async def _planning_error(_request: Request, exc: planning_errors.PlanningError) -> JSONResponse:
    status, code = _status_of(exc)
    return JSONResponse(error_body(code, exc.message, exc.field, exc.value, exc.limit,
                                   _json_safe(getattr(exc, "details", None))),
                        status_code=status)


def field_of(item: dict, body: Any) -> str:
    """The dotted input path of a pydantic error, as the client wrote it.

    Pydantic puts a tagged union's tag into the location (``path.joint.waypoints``); the client
    wrote ``path.waypoints``, so a location part that is the ``kind`` of the object there and not
    one of its keys is dropped. An unknown tag is reported on the tag field itself.
    """
    location = list(item.get("loc", ()))
    if location[:1] == ["body"]:
        location = location[1:]
    parts, node = [], body
    for part in location:
        if isinstance(node, dict) and part not in node and node.get("kind") == part:
            continue
        parts.append(str(part))
        if isinstance(node, dict):
            node = node.get(part)
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            node = node[part]
        else:
            node = None
    if item.get("type") == "union_tag_invalid":
        parts.append(str(item.get("ctx", {}).get("discriminator", "kind")).strip("'"))
    return ".".join(parts)


async def _validation_error(_request: Request, exc: RequestValidationError) -> JSONResponse:
    details = []
    for item in exc.errors():
        details.append({"field": field_of(item, exc.body), "message": item.get("msg", ""),
                        "value": _json_safe(item.get("input"))})
    first = details[0] if details else {"field": None, "message": "invalid request", "value": None}
    message = f"{first['field'] or 'request'}: {first['message']}"
    if len(details) > 1:
        message += f" (and {len(details) - 1} more)"
    return JSONResponse(error_body("invalid_request", message, first["field"], first["value"],
                                   details=details), status_code=422)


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
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(StarletteHTTPException, _http_error)
    app.add_exception_handler(Exception, _unexpected)
