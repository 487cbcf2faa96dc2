"""Cross-cutting request handling: request ids, structured logs, metrics, auth, body size.

One pure-ASGI middleware so that it also sees requests that fail before routing (bad bodies,
unknown paths) and never buffers a response.
"""

from __future__ import annotations

import hmac
import json
import logging
import time
import uuid

from service.errors import error_body
from service.metrics import Metrics

log = logging.getLogger("backhoe.requests")

OPEN_PATHS = frozenset({"/healthz", "/"})
"""Paths that need no API key (``/`` is the web page)."""

OPEN_PREFIXES = ("/page/",)
"""Path prefixes that need no API key: the web page's static files."""


class ServiceMiddleware:
    """Request id (``X-Request-ID``, echoed or made), JSON access log, Prometheus metrics, the
    optional API key (``X-API-Key``) and the request body limit."""

    def __init__(self, app, *, metrics: Metrics, api_key: str | None, max_body_bytes: int) -> None:
        self.app = app
        self.metrics = metrics
        self.api_key = api_key
        self.max_body_bytes = max_body_bytes

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        request_id = headers.get("x-request-id") or uuid.uuid4().hex
        path = scope["path"]
        started = time.perf_counter()
        status = {"code": 500}

        async def send_with_id(message):
            if message["type"] == "http.response.start":
                status["code"] = message["status"]
                message["headers"] = list(message.get("headers", [])) + [
                    (b"x-request-id", request_id.encode("latin-1"))]
            await send(message)

        try:
            refusal = self._refusal(path, headers)
            if refusal is None and "content-length" not in headers:
                receive, refusal = await self._buffered(receive)
            if refusal is not None:
                await self._respond(send_with_id, *refusal)
            else:
                await self.app(scope, receive, send_with_id)
        finally:
            elapsed = time.perf_counter() - started
            route = scope.get("route")
            endpoint = getattr(route, "path", None) or ("unmatched" if status["code"] == 404
                                                        else path)
            self.metrics.observe_request(scope["method"], endpoint, status["code"], elapsed)
            if log.isEnabledFor(logging.INFO):
                log.info(json.dumps({"request_id": request_id, "method": scope["method"],
                                     "path": path, "status": status["code"],
                                     "duration_ms": round(elapsed * 1e3, 3)}))

    def _refusal(self, path: str, headers: dict) -> tuple[int, dict] | None:
        if self.api_key and path not in OPEN_PATHS and not path.startswith(OPEN_PREFIXES):
            given = headers.get("x-api-key", "")
            if not hmac.compare_digest(given.encode(), self.api_key.encode()):
                return 401, error_body("unauthorized", "missing or wrong X-API-Key header",
                                       field="X-API-Key")
        length = headers.get("content-length")
        if length is not None and length.isdigit() and int(length) > self.max_body_bytes:
            return 413, error_body("body_too_large",
                                   f"request body of {length} bytes is over the limit",
                                   field="body", value=int(length), limit=self.max_body_bytes)
        return None

    async def _buffered(self, receive):
        """A streamed body (no Content-Length to trust), read up to the limit and replayed."""
        chunks, size = [], 0
        while True:
            message = await receive()
            if message["type"] != "http.request":
                return receive, None
            size += len(message.get("body", b""))
            if size > self.max_body_bytes:
                return receive, (413, error_body(
                    "body_too_large", f"request body is over the limit of "
                    f"{self.max_body_bytes} bytes", field="body", limit=self.max_body_bytes))
            chunks.append(message.get("body", b""))
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        sent = {"done": False}

        async def replay():
            if not sent["done"]:
                sent["done"] = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        return replay, None

    @staticmethod
    async def _respond(send, status: int, body: dict) -> None:
        payload = json.dumps(body).encode()
        await send({"type": "http.response.start", "status": status,
                    "headers": [(b"content-type", b"application/json"),
                                (b"content-length", str(len(payload)).encode())]})
        await send({"type": "http.response.body", "body": payload})
