"""Thin route handlers: convert the request, call ``planning``, convert the answer."""

from service.schemas.common import ErrorResponse

ERRORS = {status: {"model": ErrorResponse, "description": description}
          for status, description in ((404, "Unknown machine or resource"),
                                      (422, "Invalid, unreachable or infeasible request"))}
"""The error responses every route documents (one format across the API)."""
