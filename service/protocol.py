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
- Nothing bounded how long a head may take to arrive (uvicorn's keep-alive timeout runs only
  between requests, from the last answer): a client sending a header a byte a second, or
  connecting and sending nothing, held its connection forever (50 such held theirs past 20 s on
  the branch; ``benchmarks.hostile``'s framing part probes it). A head must arrive within
  ``HEAD_TIMEOUT_S`` of its first byte (or of the connection's opening): past it a partial head
  is answered 408 and the connection closed, an idle new connection closed.
- A client that half-closes its connection after a whole request (shutdown of its write side)
  still gets its answer, then the connection is closed; uvicorn closed it at the end of file,
  dropping the answer. A half-close inside a head or a body closes the connection.
- A connection is closed the way servers close after an answer the client may still be sending a
  body to (a 413 before the body, a shed, a 431): its write side shut, the answer flushed, then
  what still arrives read and dropped until the client closes too or ``LINGER_S`` pass
  (``_LingeringTransport``). Closed at once, the kernel answers the unread bytes with a reset:
  httpx's async client, sending a 2.6 MB body, lost the 413 every time (``ReadError``).
- A request the parser cannot read (a bad or repeated ``Content-Length``, a bad chunk size,
  header or request line) is answered 400 ``bad_request`` in the API's one error format naming
  what is wrong (uvicorn answers it in plain text), and the connection is closed.
"""

from __future__ import annotations

import json
import re
import sys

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

HEAD_TIMEOUT_S = 10.0
"""Seconds a request head may take to arrive, from its first byte (or the connection's opening)
to its end; the default of ``BACKHOE_READ_TIMEOUT_S``, which bounds a body."""

_SLOW_HEAD_BODY = json.dumps(error_body(
    "request_timeout", f"the request line and headers did not arrive within {HEAD_TIMEOUT_S:g} s",
    field="headers", limit=HEAD_TIMEOUT_S)).encode()
HEAD_TIMED_OUT = (b"HTTP/1.1 408 Request Timeout\r\ncontent-type: application/json\r\n"
                  b"connection: close\r\nx-content-type-options: nosniff\r\ncontent-length: "
                  b"%d\r\n\r\n" % len(_SLOW_HEAD_BODY)) + _SLOW_HEAD_BODY
"""The whole answer to a head still unfinished ``HEAD_TIMEOUT_S`` after it began."""


BAD_PARTS = (("content-length", "Content-Length", "one decimal count of bytes, at most once"),
             ("chunk", "Transfer-Encoding", "chunks sized in hexadecimal"),
             ("transfer-encoding", "Transfer-Encoding", "chunked, at most once"),
             ("header", "headers", "name: value lines of visible characters"),
             ("url", "url", "a path of URL characters"),
             ("method", "method", "an HTTP method"),
             ("version", "version", "HTTP/1.0 or HTTP/1.1"))
"""(phrase of the parser's reason, lowercase) -> the field it names and what that field must be."""


def bad_request(reason: str, data: bytes) -> bytes:
    """The whole 400 answer to a request the parser refused for ``reason``; ``data``, the bytes
    it was reading, gives the value of a bad ``Content-Length``."""
    field, limit = next(((name, rule) for phrase, name, rule in BAD_PARTS
                         if phrase in reason.lower()), ("request", "HTTP/1.1"))
    value = None
    if field == "Content-Length":
        value = [v.decode("latin-1").strip() for v in
                 re.findall(rb"(?im)^content-length[ \t]*:([^\r\n]*)", data[:MAX_HEAD_BYTES])]
    body = json.dumps(error_body("bad_request", f"the request cannot be read as HTTP/1.1: "
                                 f"{reason}", field=field, value=value, limit=limit)).encode()
    return (b"HTTP/1.1 400 Bad Request\r\ncontent-type: application/json\r\nconnection: "
            b"close\r\nx-content-type-options: nosniff\r\ncontent-length: %d\r\n\r\n"
            % len(body)) + body


LINGER_S = 2.0
"""Seconds a closed connection still reads, and drops, what its client sends
(``_LingeringTransport``)."""


class _LingeringTransport:
    """The connection's transport with ``close`` deferred as above; everything else is the
    transport's own. (Without ``write_eof``, a close is at once.)"""

    def __init__(self, transport, loop) -> None:
        self._transport, self._loop = transport, loop
        self.lingering = False      # closed by the server, reading what still arrives
        self._timer = None

    def __getattr__(self, name):
        return getattr(self._transport, name)

    def is_closing(self) -> bool:
        return self.lingering or self._transport.is_closing()

    def write(self, data: bytes) -> None:
        if not self.lingering:
            self._transport.write(data)

    def close(self) -> None:
        transport = self._transport
        if self.lingering or transport.is_closing():
            return
        self.lingering = True
        if not getattr(transport, "can_write_eof", lambda: False)():
            transport.close()
            return
        transport.write_eof()
        transport.resume_reading()      # flow control may have paused it
        self._timer = self._loop.call_later(LINGER_S, transport.close)

    def lost(self) -> None:
        """The connection is gone (the client closed, or ``LINGER_S`` passed)."""
        if self._timer is not None:
            self._timer.cancel()
            self._timer = None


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
    """``HttpToolsProtocol`` with request heads bounded in size and time, half-closes answered,
    and full-gate sheds answered at once."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._head_bytes = 0        # bytes of the head being received so far
        self._in_head = True        # between requests or inside a head (not a body)
        self._head_done = False     # a head was completed by the data being parsed
        self._data = b""            # the bytes being parsed
        self._head_timer = None     # the call closing a head too slow to arrive

    def connection_made(self, transport) -> None:
        super().connection_made(_LingeringTransport(transport, self.loop))
        self._start_head_timer()

    def connection_lost(self, exc) -> None:
        self._stop_head_timer()
        self.transport.lost()
        super().connection_lost(exc)

    def eof_received(self) -> bool | None:
        """A half-close after a whole request keeps the connection open for its answer (then it
        closes); anywhere else the connection closes."""
        if (not self.transport.lingering and self.cycle is not None and not self.cycle.response_complete
                and not self.cycle.more_body and self._in_head and not self._head_bytes):
            self.cycle.keep_alive = False
            return True
        return None

    def data_received(self, data: bytes) -> None:
        if self.transport.lingering:
            return                  # what a client sends after the answer is dropped
        self._head_done, began_in_head = False, self._in_head
        if began_in_head and (self.cycle is None or self.cycle.response_complete):
            self._start_head_timer()          # a head begins (its timer runs from here)
        self._data = data
        super().data_received(data)
        self._data = b""            # (an idle connection keeps no chunk)
        if self._head_done or not began_in_head:
            self._head_bytes = 0    # (a next head begun in the same data is not counted)
        elif self._in_head and not self.transport.is_closing():
            self._head_bytes += len(data)       # begun and ended in a head: all of it was head
            if self._head_bytes > MAX_HEAD_BYTES:
                self._answer_and_close(HEAD_TOO_LARGE)

    def on_response_complete(self) -> None:
        super().on_response_complete()
        if self._head_bytes and not self.transport.is_closing():
            self._start_head_timer()        # a pipelined head began during the answer

    def _start_head_timer(self) -> None:
        if self._head_timer is None:
            self._head_timer = self.loop.call_later(HEAD_TIMEOUT_S, self._head_too_slow)

    def _stop_head_timer(self) -> None:
        if self._head_timer is not None:
            self._head_timer.cancel()
            self._head_timer = None

    def _head_too_slow(self) -> None:
        self._head_timer = None
        if self.transport.is_closing() or not self._in_head:
            return
        if self.cycle is not None and not self.cycle.response_complete:
            return                  # an answer is still being made: the head waits for it
        if self._head_bytes:
            self._answer_and_close(HEAD_TIMED_OUT)
        else:
            self.transport.close()  # nothing sent: an idle connection, closed

    def on_message_complete(self) -> None:
        self._in_head = True
        super().on_message_complete()

    def on_headers_complete(self) -> None:
        self._in_head, self._head_done = False, True
        self._stop_head_timer()
        if self.transport.is_closing():     # a request pipelined behind one answered here
            self.cycle = _Answered
            return
        if self._head_size() > MAX_HEAD_BYTES:      # a head that arrived within one read
            self._answer_and_close(HEAD_TOO_LARGE)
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

    def _head_size(self) -> int:
        """Bytes of the head just parsed, from what the parser kept of it: the request line
        ("METHOD URL HTTP/1.1" and CRLF), each header line ("name: value" and CRLF) and the
        blank line (the optional whitespace around a value, which the parser drops, is not
        counted). ``data_received`` counts the heads that span reads as their bytes arrive;
        this one also sees a head that began and ended within one read (up to 64 kB)."""
        return (len(self.parser.get_method()) + len(self.url) + len(" HTTP/1.1\r\n") + 1
                + sum(len(name) + len(value) + 4 for name, value in self.headers) + 2)

    def send_400_response(self, msg: str) -> None:
        """uvicorn's answer to a parser error (called where it is caught), in the API's form."""
        error = sys.exc_info()[1]
        self.transport.write(bad_request(str(error) if error is not None else msg, self._data))
        self.transport.close()      # (a request already begun sees the disconnect, as in uvicorn)

    def _answer_and_close(self, answer: bytes) -> None:
        self.transport.write(answer)
        self.transport.close()
        self.cycle = _Answered       # the parser's later callbacks see a finished request
        self._in_head = False
