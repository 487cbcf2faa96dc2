"""Errors of the service itself, not of the request's plan: an Accept header it cannot answer,
a body it does not read, a full queue, a worker process lost. They carry what the library's
errors carry (``planning.errors``: message, field, value, limit) and are mapped to a status in
the same place (``errors.py``), but are not part of the library's tree."""

from __future__ import annotations

from typing import Any


class ServiceError(Exception):
    """Base class: a request the service refuses or loses, with a message for a person."""

    def __init__(self, message: str, *, field: str | None = None, value: Any = None,
                 limit: Any = None) -> None:
        super().__init__(message)
        self.message, self.field, self.value, self.limit = message, field, value, limit
        self.details: list = []


class UnsupportedMediaType(ServiceError):
    """A request body in a media type or encoding the endpoint does not read (415)."""


class InvalidBody(Exception):
    """A request body its schema refuses (422), carrying its finished error answer
    (``errors.validation_error_body``): small whatever the body, so it crosses from a worker
    process as cheaply as it is sent."""

    def __init__(self, payload: dict) -> None:
        super().__init__(payload)
        self.payload = payload
