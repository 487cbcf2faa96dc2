"""Cross-cutting request handling: request ids, structured logs, metrics, auth, admission, body
size, HEAD, security headers.

One pure-ASGI middleware so that it also sees requests that fail before routing (bad bodies,
unknown paths) and never buffers a response. A request body is read here, whatever its framing
(Content-Length, chunked, or both), counted in bytes as they arrive and refused with a 413 as
soon as it passes the limit, or with a 408 when the client leaves it unfinished past the read
timeout; the application then reads it from memory.
"""

from __future__ import annotations

import hmac
import json
import logging
import re
import time
import uuid

import anyio
from starlette.routing import Match

from service.admission import Admission
from service.errors import error_body
from service.execution import TIMING
from service.metrics import Metrics

log = logging.getLogger("backhoe.requests")

OPEN_PATHS = frozenset({"/healthz", "/"})
"""Paths that need no API key (``/`` is the web page)."""

OPEN_PREFIXES = ("/page/",)
"""Path prefixes that need no API key: the web page's static files."""

REQUEST_ID = re.compile(r"^[A-Za-z0-9._:-]{1,128}$")
"""A client's ``X-Request-ID`` is echoed when it matches this; otherwise a new id is made."""

METHODS = frozenset({"GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS"})
"""Methods counted by name in the metrics; any other is counted as ``other``."""

PAGE_HEADERS = [
    (b"content-security-policy",
     b"default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
     b"img-src 'self' data:; connect-src 'self'; frame-ancestors 'none'; base-uri 'none'; "
     b"form-action 'self'"),
    (b"x-frame-options", b"DENY"),
    (b"referrer-policy", b"no-referrer"),
]
"""Extra headers of the web page's answers: nothing but its own files, never in a frame."""

LOGGED_PATH_CHARS = 200


def _is_page(path: str) -> bool:
    return path == "/" or path.startswith(OPEN_PREFIXES)


class ServiceMiddleware:
    """Request id (``X-Request-ID``, echoed when valid or made), JSON access log, Prometheus
    metrics labelled by route template, the optional API key (``X-API-Key``), admission of work
    requests (``service/admission.py``), the request body limit and read timeout, HEAD wherever
    GET is, and security headers. The request's arrival time is ``request.state.arrived``
    (perf_counter, s): its budget starts there."""

    def __init__(self, app, *, metrics: Metrics, api_key: str | None, max_body_bytes: int,
                 read_timeout_s: float, routes: list, admission: Admission | None = None,
                 shed_in_protocol: bool = True) -> None:
        self.app = app
        self.admission = admission
        self.metrics = metrics
        self.api_key = api_key
        self.max_body_bytes = max_body_bytes
        self.read_timeout_s = read_timeout_s
        self.routes = routes
        if admission is not None and shed_in_protocol:
            admission.protocol_shed = self.shed_answer
            http_head = [b"HTTP/1.1 %d Service Unavailable\r\n" % admission.shed_answer[0],
                         b"content-type: application/json\r\nconnection: close\r\n",
                         b"x-content-type-options: nosniff\r\n"]
            http_head += [name + b": " + value + b"\r\n" for name, value in admission.shed_answer[2]]
            http_head.append(b"content-length: %d\r\n" % len(admission.shed_answer[1]))
            self._shed_head = b"".join(http_head)

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
        request_id = _request_id(headers)
        path = scope["path"]
        head = scope["method"] == "HEAD"
        if head:       # answered as GET without the body
            scope = {**scope, "method": "GET"}
        extra = [(b"x-request-id", request_id.encode()), (b"x-content-type-options", b"nosniff")]
        if _is_page(path):
            extra += PAGE_HEADERS
        started = time.perf_counter()
        status = {"code": 500}
        timing: dict[str, float] = {}
        TIMING.set(timing)

        async def send_with_headers(message):
            if message["type"] == "http.response.start":
                status["code"] = message["status"]
                message = {**message, "headers": list(message.get("headers", [])) + extra
                           + [(b"server-timing", _server_timing(timing, started))]}
            elif head and message["type"] == "http.response.body":
                message = {**message, "body": b""}
            await send(message)

        gated = self.admission is not None and self.admission.gates(scope["method"], path)
        entered = False
        try:
            refusal = self._refusal(path, headers)
            if refusal is None and gated and self.admission.full():
                refusal = self.admission.shed_answer      # at once: the body is never read
            if refusal is None:
                receive, refusal = await self._buffered(receive)
            if refusal is None and gated:
                entered = self.admission.enter()
                if not entered:
                    refusal = self.admission.shed_answer
            if refusal is not None:
                await self._respond(send_with_headers, *refusal)
            else:
                scope.setdefault("state", {})["arrived"] = started   # budgets start here
                await self.app(scope, receive, send_with_headers)
        finally:
            if entered:
                self.admission.leave()
            method = scope["method"] if scope["method"] in METHODS else "other"
            self._record(request_id, "HEAD" if head else method, path,
                         path if gated else self._endpoint(scope), status["code"], started)

    def shed_answer(self, path: str, raw_headers: list) -> bytes | None:
        """The whole HTTP answer (bytes) of a ``POST`` to ``path`` when the gate is full, as
        ``__call__`` would give it, recorded likewise; None when ``__call__`` must see the
        request (not a work path, or refused first: key, declared size)."""
        started = time.perf_counter()
        if path not in self.admission.WORK_PATHS:
            return None
        headers = {k.decode("latin-1"): v.decode("latin-1") for k, v in raw_headers}
        if self._refusal(path, headers) is not None:
            return None
        request_id = _request_id(headers)
        answer = (self._shed_head + b"x-request-id: " + request_id.encode() + b"\r\n\r\n"
                  + self.admission.shed_answer[1])
        self._record(request_id, "POST", path, path, self.admission.shed_answer[0], started)
        return answer

    def _record(self, request_id: str, method: str, path: str, endpoint: str, status: int,
                started: float) -> None:
        """A finished request in the metrics and the log."""
        elapsed = time.perf_counter() - started
        self.metrics.observe_request(method, endpoint, status, elapsed)
        if log.isEnabledFor(logging.INFO):
            log.info(json.dumps({"request_id": request_id, "method": method,
                                 "path": path[:LOGGED_PATH_CHARS], "status": status,
                                 "duration_ms": round(elapsed * 1e3, 3)}))

    def _endpoint(self, scope) -> str:
        """The route template of the request (``/machines/{machine_id}``), ``unmatched`` when no
        route matches its path: a label set bounded by the routes, not by what clients send."""
        route = scope.get("route")
        if route is None:
            probe = {**scope, "method": "GET"} if scope["method"] not in METHODS else scope
            route = next((r for r in self.routes if r.matches(probe)[0] != Match.NONE), None)
        return getattr(route, "path", None) or "unmatched"

    def _refusal(self, path: str, headers: dict) -> tuple[int, bytes, list] | None:
        if self.api_key and path not in OPEN_PATHS and not path.startswith(OPEN_PREFIXES):
            given = headers.get("x-api-key", "")
            if not hmac.compare_digest(given.encode("latin-1"), self.api_key.encode()):
                return _answer(401, error_body("unauthorized", "missing or wrong X-API-Key "
                                               "header", field="X-API-Key"))
        length = headers.get("content-length", "")
        if length.isdigit() and int(length) > self.max_body_bytes:
            return _answer(413, self._too_large(int(length)))
        return None

    def _too_large(self, size: int | None) -> dict:
        said = f"of {size} bytes " if size is not None else ""
        return error_body("body_too_large", f"request body {said}is over the limit of "
                          f"{self.max_body_bytes} bytes", field="body", value=size,
                          limit=self.max_body_bytes)

    async def _buffered(self, receive):
        """The body read to its end (at most the limit, within the read timeout) and replayed."""
        chunks, size = [], 0
        try:
            with anyio.fail_after(self.read_timeout_s):
                while True:
                    message = await receive()
                    if message["type"] != "http.request":
                        return receive, None       # the client went away
                    chunk = message.get("body", b"")
                    size += len(chunk)
                    if size > self.max_body_bytes:
                        return receive, _answer(413, self._too_large(None))
                    chunks.append(chunk)
                    if not message.get("more_body", False):
                        break
        except TimeoutError:
            return receive, _answer(408, error_body(
                "request_timeout", f"the request body did not arrive within "
                f"{self.read_timeout_s:g} s", field="body", limit=self.read_timeout_s))
        body = b"".join(chunks)
        sent = {"done": False}

        async def replay():
            if not sent["done"]:
                sent["done"] = True
                return {"type": "http.request", "body": body, "more_body": False}
            return await receive()

        return replay, None

    @staticmethod
    async def _respond(send, status: int, payload: bytes, headers: list) -> None:
        await send({"type": "http.response.start", "status": status,
                    "headers": [(b"content-type", b"application/json"),
                                (b"content-length", str(len(payload)).encode()),
                                (b"connection", b"close"), *headers]})
        await send({"type": "http.response.body", "body": payload})


def _server_timing(timing: dict, started: float) -> bytes:
    """``Server-Timing``: ``total``, from the request's arrival to its answer's start, and the
    ``TIMING`` parts recorded (ms)."""
    parts = [("total", time.perf_counter() - started), *sorted(timing.items())]
    return ", ".join(f"{name};dur={seconds * 1e3:.3f}" for name, seconds in parts).encode()


def _request_id(headers: dict) -> str:
    """The client's ``X-Request-ID`` when valid, else a new one (``headers``: lower-case
    names)."""
    given = headers.get("x-request-id", "")
    return given if REQUEST_ID.match(given) else uuid.uuid4().hex


def _answer(status: int, body: dict) -> tuple[int, bytes, list]:
    """A refusal: (status, JSON bytes, extra headers)."""
    return status, json.dumps(body).encode(), []
