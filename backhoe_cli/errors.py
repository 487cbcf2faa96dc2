"""Errors the command line reports as one line (exit code 2) instead of a traceback."""

from __future__ import annotations

import re
from typing import Any

import pydantic

from planning.errors import PlanningError
from service.errors import field_of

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


def _limit_of(item: dict) -> Any:
    """The bound a pydantic error item names (ge, le, gt, lt, lengths, expected literals)."""
    ctx = item.get("ctx") or {}
    for key in ("ge", "le", "gt", "lt", "min_length", "max_length", "expected"):
        if key in ctx:
            return ctx[key]
    return None


def describe(exc: BaseException, body: Any = None) -> str:
    """One line naming the field, the value and the limit of a validation or planning error.

    ``body`` is the request as given (to name fields as written).
    """
    if isinstance(exc, pydantic.ValidationError):
        items = exc.errors(include_url=False)
        first = items[0]
        field = field_of(first, body) or "request"
        message = str(first.get("msg", "invalid")).removeprefix("Value error, ")
        text = f"invalid request: {field}: {message}"
        if first.get("type") != "missing" and "input" in first and first["loc"]:
            text += f" (value {_short(first['input'])}"
            limit = _limit_of(first)
            text += f", limit {_short(limit)})" if limit is not None else ")"
        if len(items) > 1:
            text += f"; and {len(items) - 1} more"
        return text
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
