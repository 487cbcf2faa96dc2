"""Thin route handlers: convert the request, call ``planning``, convert the answer."""

from application.schemas.common import ErrorResponse

ERRORS = {status: {"model": ErrorResponse, "description": description}
          for status, description in (
              (400, "A request the HTTP parser cannot read (`bad_request`, naming the part: "
                    "`Content-Length`, `Transfer-Encoding`, `headers`...)"),
              (401, "Missing or wrong X-API-Key (when the service has a key)"),
              (404, "Unknown machine, scenario or resource"),
              (408, "Request head or body not received within its read timeout"),
              (413, "Request body over the size limit"),
              (415, "Body not sent as `Content-Type: application/json`, or compressed "
                    "(`Content-Encoding`)"),
              (422, "Invalid, unreachable or infeasible request, no plan the optimiser "
                    "could find, or a body that is not readable JSON (field `body`)"),
              (503, "Time budget exceeded (`budget_exceeded`), too many requests waiting "
                    "(`overloaded`, with `Retry-After`), or a worker process lost"))}
"""The error responses every route documents (one format across the API)."""


def media_responses(description: str) -> dict:
    """The documented answers of an endpoint that negotiates JSON against CSV (``Accept``)."""
    return {**ERRORS,
            200: {"description": description,
                  "content": {"text/csv": {"schema": {"type": "string"},
                                           "example": "t [s],joints.boom.angle [rad],...\n"}}},
            406: {"model": ErrorResponse, "description": "The Accept header admits neither "
                                                         "application/json nor text/csv"}}
