"""Errors the command line reports as one line (exit code 2) instead of a traceback."""

from __future__ import annotations

import re
from typing import Any

import pydantic

from application.fields import bound_of, field_of
from planning.errors import PlanningError

USAGE_ERROR = 2
"""Exit code of a request the tools cannot fulfil (bad flags, invalid or infeasible request)."""


class CliError(Exception):
    """A problem with the command line itself (a missing file, an unknown output format)."""


def _short(value: Any) -> str:
    """A value for a one-line message: floats with 6 significant digits, long things cut."""
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (list, tuple)):
        text = "[" + ", ".join(_short(v) for v in value) + "]"
    else:
        text = repr(value) if isinstance(value, str) else str(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _schema(title: str):
    """The request schema a validation error's ``title`` names, or None."""
    from application.schemas.kinematics import KinematicsRequest
    from application.schemas.plan import PlanRequest
    from application.schemas.simulate import SimulateRequest

    return {schema.__name__: schema for schema in (PlanRequest, SimulateRequest,
                                                   KinematicsRequest)}.get(title)


def _problem(item: dict, body: Any, model=None) -> str:
    """One pydantic error item: the field as written, the message, the value and the limit
    (``model``: the schema validated, for the limits pydantic's errors do not carry)."""
    field = field_of(item, body) or "request"
    text = f"{field}: {str(item.get('msg', 'invalid')).removeprefix('Value error, ')}"
    if item.get("type") != "missing" and "input" in item and item["loc"]:
        limit = bound_of(item, model)
        text += f" (value {_short(item['input'])}"
        text += f", limit {_short(limit)})" if limit is not None else ")"
    return text


def describe(exc: BaseException, body: Any = None) -> str:
    """The field, the value and the limit of a validation or planning error: one line, or a line
    per problem when a request has several.

    ``body`` is the request as given (to name fields as written).
    """
    if isinstance(exc, pydantic.ValidationError):
        model = _schema(exc.title)
        lines = [_problem(item, body, model) for item in exc.errors(include_url=False)]
        if len(lines) == 1:
            return f"invalid request: {lines[0]}"
        return f"invalid request, {len(lines)} problems:\n" + "\n".join(f"  {line}" for line in lines)
    if isinstance(exc, PlanningError):
        kind = re.sub(r"(?<!^)(?=[A-Z])", " ", type(exc).__name__).lower()
        text = f"{kind}: {exc.field}: {exc.message}" if exc.field else f"{kind}: {exc.message}"
        extra = []
        if exc.value is not None:
            extra.append(f"value {_short(exc.value)}")
        if exc.limit is not None:
            extra.append(f"limit {_short(exc.limit)}")
        return text + (f" ({', '.join(extra)})" if extra else "")
    return f"error: {exc}"
