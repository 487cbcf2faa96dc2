"""The HTTP protocol the service runs under: uvicorn's httptools protocol with a bound on request
heads and work requests shed in the parser's callback when the admission gate is full.

    uvicorn service.app:app --http service.protocol:ServiceProtocol

(``make serve``, the image, the tests and the benchmarks run it so.) Why:

- httptools parses in C: with uvicorn's pure-Python h11, a burst of 500 requests, even to an app
  that only answers 503, kept the event loop busy 100-170 ms at a stretch, and ``/healthz``
  waited that long (``python -m benchmarks.hostile --only burst``).
- httptools has no limit on a request's head (h11 had 16 kB): it would buffer, and re-copy, a
  header line without end. ``MAX_HEAD_BYTES`` is counted here as the bytes arrive; past it the
  answer is 431 and the connection is closed.
- A shed request costs an ASGI task, the middleware stack and a response through uvicorn's
  cycle, about 0.3 ms each: 500 at once held ``/healthz`` behind them for 100-200 ms. When the
  process's gate (``service/admission.py``) is full, a ``POST`` to a work path is answered here
  instead, from bytes made once, as the middleware would answer it (same body, ``Retry-After``,
  ``X-Request-ID``, ``nosniff``, counted in the metrics and logged), and its body is never read.
  Requests the middleware would refuse first (a wrong API key, a body over the limit) go on to
  it, and so does everything when CORS is configured (its headers are the CORS middleware's).
"""

from __future__ import annotations

import json

import httptools
from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

from service import admission as gates
from service.errors import error_body

UVICORN_ARGS = ("--http", "service.protocol:ServiceProtocol")
"""What ``uvicorn service.app:app`` needs to run this protocol."""

MAX_HEAD_BYTES = 16_384
"""Bytes of a request head (request line and headers) accepted; h11's default, uvicorn's
``--h11-max-incomplete-event-size``."""

_HEAD_BODY = json.dumps(error_body(
    "headers_too_large", f"the request line and headers are over the limit of {MAX_HEAD_BYTES} "
    "bytes", field="headers", limit=MAX_HEAD_BYTES)).encode()
HEAD_TOO_LARGE = (b"HTTP/1.1 431 Request Header Fields Too Large\r\ncontent-type: "
                  b"application/json\r\nconnection: close\r\nx-content-type-options: nosniff"
                  b"\r\ncontent-length: %d\r\n\r\n" % len(_HEAD_BODY)) + _HEAD_BODY
"""The whole answer to a head over ``MAX_HEAD_BYTES``."""


class _Answered:
    """Stands for the request cycle of a request answered in the protocol: complete, nothing to
    wake."""

    response_complete = True
    disconnected = False

    class message_event:  # noqa: N801 - the attribute uvicorn's protocol sets on disconnect
        @staticmethod
        def set() -> None:
            pass


class ServiceProtocol(HttpToolsProtocol):
    """``HttpToolsProtocol`` with request heads bounded and full-gate sheds answered at once."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._head_bytes = 0        # bytes of the head being received so far
        self._in_head = True        # between requests or inside a head (not a body)
        self._head_done = False     # a head was completed by the data being parsed

    def data_received(self, data: bytes) -> None:
        self._head_done, began_in_head = False, self._in_head
        super().data_received(data)
        if self._head_done or not began_in_head:
            self._head_bytes = 0    # (a next head begun in the same data is not counted)
        elif self._in_head and not self.transport.is_closing():
            self._head_bytes += len(data)       # begun and ended in a head: all of it was head
            if self._head_bytes > MAX_HEAD_BYTES:
                self._answer_and_close(HEAD_TOO_LARGE)

    def on_message_complete(self) -> None:
        self._in_head = True
        super().on_message_complete()

    def on_headers_complete(self) -> None:
        self._in_head, self._head_done = False, True
        if self.transport.is_closing():     # a request pipelined behind one answered here
            self.cycle = _Answered
            return
        gate = gates.active
        if (gate is not None and gate.protocol_shed is not None and gate.full()
                and self.parser.get_method() == b"POST"):
            path = httptools.parse_url(self.url).path.decode("latin-1")
            answer = gate.protocol_shed(path, self.headers)
            if answer is not None:
                self._answer_and_close(answer)
                return
        super().on_headers_complete()

    def _answer_and_close(self, answer: bytes) -> None:
        self.transport.write(answer)
        self.transport.close()
        self.cycle = _Answered       # the parser's later callbacks see a finished request
        self._in_head = False
