"""Thin route handlers: convert the request, call ``planning``, convert the answer."""

from service.schemas.common import ErrorResponse

ERRORS = {status: {"model": ErrorResponse, "description": description}
          for status, description in (
              (401, "Missing or wrong X-API-Key (when the service has a key)"),
              (404, "Unknown machine, scenario or resource"),
              (413, "Request body over the size limit"),
              (422, "Invalid, unreachable or infeasible request, or no plan the optimiser "
                    "could find"),
              (503, "Time budget exceeded"))}
"""The error responses every route documents (one format across the API)."""


def media_responses(description: str) -> dict:
    """The documented answers of an endpoint that negotiates JSON against CSV (``Accept``)."""
    return {**ERRORS,
            200: {"description": description,
                  "content": {"text/csv": {"schema": {"type": "string"},
                                           "example": "t [s],joints.boom.angle [rad],...\n"}}},
            406: {"model": ErrorResponse, "description": "The Accept header admits neither "
                                                         "application/json nor text/csv"}}
