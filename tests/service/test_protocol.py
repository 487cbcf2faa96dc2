"""The HTTP protocol the service runs under (``service/protocol.py``): request heads bounded, and
a full gate's sheds answered before any ASGI task, as the middleware answers them."""

import asyncio
import json

import pytest
from uvicorn.config import Config
from uvicorn.server import ServerState

from service import admission as gates
from service.app import create_app
from service.protocol import MAX_HEAD_BYTES, ServiceProtocol
from service.settings import Settings
from tests.service.test_hostile import _asgi

BODY = json.dumps({"scenario": "paper-digging", "method": "toppra"}).encode()


class Transport:
    """What the protocol writes, and whether it closed the connection."""

    def __init__(self) -> None:
        self.written, self.closed = b"", False

    def get_extra_info(self, name, default=None):
        return {"sockname": ("127.0.0.1", 8000), "peername": ("127.0.0.1", 40000)}.get(name,
                                                                                       default)

    def write(self, data: bytes) -> None:
        self.written += data

    def close(self) -> None:
        self.closed = True

    def is_closing(self) -> bool:
        return self.closed

    def pause_reading(self) -> None:
        pass

    def resume_reading(self) -> None:
        pass


def _served(monkeypatch, **changes):
    """An app as uvicorn would serve it under ``ServiceProtocol`` (its gate the active one), and
    a function making a connection to it: (app, connect)."""
    app = create_app(Settings.from_environment(warm_up=False, log_level="warning", **changes))
    app.middleware_stack = app.build_middleware_stack()     # as on its first call
    monkeypatch.setattr(gates, "active", app.state.admission)
    config = Config(app=app, http=ServiceProtocol, lifespan="off")
    config.load()
    state = ServerState()

    def connect(transport=None):
        protocol = ServiceProtocol(config, state, {})
        transport = transport or Transport()
        protocol.connection_made(transport)
        return protocol, transport, state

    return app, connect


def _answer(raw: bytes) -> tuple[int, dict, bytes]:
    head, _, body = raw.partition(b"\r\n\r\n")
    lines = head.decode("latin-1").split("\r\n")
    fields = dict(line.split(": ", 1) for line in lines[1:])
    return int(lines[0].split()[1]), {k.lower(): v for k, v in fields.items()}, body


def _post(path: str = "/plan", extra: str = "") -> bytes:
    return (f"POST {path} HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n{extra}"
            f"Content-Length: {len(BODY)}\r\n\r\n").encode() + BODY


def test_a_full_gate_is_shed_in_the_protocol_as_the_middleware_sheds_it(monkeypatch):
    app, connect = _served(monkeypatch)
    admission = app.state.admission
    for _ in range(admission.capacity):
        admission.enter()

    async def main():
        protocol, transport, state = connect()
        protocol.data_received(_post(extra="X-Request-ID: burst-7\r\n"))
        tasks = len(state.tasks)
        by_asgi = await _asgi(app, "POST", "/plan", [("content-type", "application/json")],
                              [BODY])
        return transport, tasks, by_asgi

    transport, tasks, by_asgi = asyncio.run(main())
    status, headers, body = _answer(transport.written)
    assert tasks == 0 and transport.closed          # answered before any ASGI task
    assert status == by_asgi["status"] == 503
    assert json.loads(body) == json.loads(by_asgi["body"])
    assert json.loads(body)["error"]["code"] == "overloaded"
    assert headers["retry-after"] == by_asgi["headers"]["retry-after"] == "1"
    assert headers["x-request-id"] == "burst-7" and headers["x-content-type-options"] == "nosniff"
    assert int(headers["content-length"]) == len(body)
    metrics = app.state.metrics.render().decode()
    assert 'backhoe_requests_total{endpoint="/plan",method="POST",status="503"} 2.0' in metrics


def test_requests_pipelined_behind_a_shed_one_are_dropped_with_its_connection(monkeypatch):
    app, connect = _served(monkeypatch)
    for _ in range(app.state.admission.capacity):
        app.state.admission.enter()

    async def main():
        protocol, transport, state = connect()
        protocol.data_received(_post() + b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n" + _post())
        return transport, len(state.tasks)

    transport, tasks = asyncio.run(main())
    assert tasks == 0 and transport.closed
    assert transport.written.count(b"HTTP/1.1 ") == 1 and _answer(transport.written)[0] == 503


@pytest.mark.parametrize("request_bytes,changes", [
    (b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n", {}),             # not work
    (_post("/machines"), {}),                                       # not a work path
    (_post(), {"api_key": "secret"}),                               # no key: the 401 comes first
    (_post(), {"cors_origins": "http://page.example"}),             # CORS headers belong on it
])
def test_what_the_middleware_must_see_goes_on_to_the_app(monkeypatch, request_bytes, changes):
    app, connect = _served(monkeypatch, **changes)
    for _ in range(app.state.admission.capacity):
        app.state.admission.enter()

    async def main():
        protocol, transport, state = connect()
        protocol.data_received(request_bytes)
        started = len(state.tasks)
        await asyncio.gather(*state.tasks)
        return transport, started

    transport, started = asyncio.run(main())
    assert started == 1
    status, _headers, _body = _answer(transport.written)
    assert status in (200, 401, 405, 503)


def test_request_heads_are_bounded_but_bodies_are_not_counted_as_heads(monkeypatch):
    _app, connect = _served(monkeypatch)

    async def main():
        protocol, transport, state = connect()
        protocol.data_received(b"GET /healthz HTTP/1.1\r\nHost: x\r\nX-Long: ")
        sizes = []
        while not transport.closed:
            protocol.data_received(b"a" * 4096)
            sizes.append(4096)
        long_head = transport

        # a body of 31 kB (parsed on the event loop): its last 30 kB arrive in one piece, which
        # ends the request
        protocol, transport, state = connect()
        body = b"[" + b"0," * 15_500 + b"0]"
        head = (f"POST /kinematics HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                f"Content-Length: {len(body)}\r\n\r\n").encode()
        protocol.data_received(head + body[:1000])
        protocol.data_received(body[1000:])
        await asyncio.gather(*state.tasks)
        return long_head, sum(sizes), transport

    long_head, sent, transport = asyncio.run(main())
    status, headers, body = _answer(long_head.written)
    assert status == 431 and long_head.closed
    assert json.loads(body)["error"]["limit"] == MAX_HEAD_BYTES
    assert MAX_HEAD_BYTES < sent + 40 <= MAX_HEAD_BYTES + 4096 + 40
    status, _headers, _body = _answer(transport.written)
    assert status == 422        # the body read and refused by the app, not cut as a head


@pytest.mark.parametrize("extra", [MAX_HEAD_BYTES, 40_000, 60_000])
def test_a_long_head_arriving_in_one_read_is_a_431(monkeypatch, extra):
    """A head over the limit that begins and ends within one read (the event loop reads up to
    64 kB) is refused as one arriving in pieces is; one just under the limit is served."""
    _app, connect = _served(monkeypatch)

    def answer(header_bytes: int):
        async def main():
            protocol, transport, state = connect()
            protocol.data_received(b"GET /healthz HTTP/1.1\r\nHost: x\r\nX-Long: "
                                   + b"a" * header_bytes + b"\r\n\r\n")
            await asyncio.gather(*state.tasks)
            return transport
        return asyncio.run(main())

    refused = answer(extra)
    status, _headers, body = _answer(refused.written)
    assert status == 431 and refused.closed
    assert json.loads(body)["error"]["limit"] == MAX_HEAD_BYTES
    fitting = MAX_HEAD_BYTES - len(b"GET /healthz HTTP/1.1\r\nHost: x\r\nX-Long: \r\n\r\n")
    status, _headers, _body = _answer(answer(fitting).written)
    assert status == 200


@pytest.mark.parametrize("head, field, value", [
    (b"POST /plan HTTP/1.1\r\nHost: x\r\nContent-Length: -5\r\n\r\n", "Content-Length", ["-5"]),
    (b"POST /plan HTTP/1.1\r\nHost: x\r\nContent-Length: 5\r\ncontent-length: 6\r\n\r\n",
     "Content-Length", ["5", "6"]),
    (b"POST /plan HTTP/1.1\r\nHost: x\r\nContent-Length: 1e11\r\n\r\n", "Content-Length",
     ["1e11"]),
    (b"POST /plan HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n\r\nzz\r\n",
     "Transfer-Encoding", None),
    (b"GET /healthz HTTP/1.1\r\nBad Header\r\n\r\n", "headers", None),
    (b"GET /\x01 HTTP/1.1\r\n\r\n", "url", None),
    (b"GET /healthz HTTP/9.9\r\n\r\n", "version", None),
])
def test_unreadable_requests_are_a_json_400_naming_the_part(monkeypatch, head, field, value):
    """uvicorn answers a parser error with a plain-text 400; the protocol answers it in the
    API's error format, naming the header (and a bad Content-Length's values), and closes."""
    _app, connect = _served(monkeypatch)

    async def main():
        protocol, transport, state = connect()
        protocol.data_received(head)
        begun = len(state.tasks)     # a chunked body's request had begun
        protocol.connection_lost(None)      # as the closed transport reports it
        await asyncio.gather(*state.tasks)
        return transport, begun

    transport, begun = asyncio.run(main())
    assert transport.closed and begun == (field == "Transfer-Encoding")
    status, headers, body = _answer(transport.written)
    assert (status, headers["content-type"]) == (400, "application/json")
    assert int(headers["content-length"]) == len(body)
    error = json.loads(body)["error"]
    assert (error["code"], error["field"], error["value"]) == ("bad_request", field, value)
    assert error["message"].startswith("the request cannot be read as HTTP/1.1") and error["limit"]


def test_a_head_too_slow_to_arrive_is_a_408_and_an_idle_connection_closes(monkeypatch):
    """A head has ``HEAD_TIMEOUT_S`` from its first byte (a new connection from its opening):
    then a partial head is answered 408 and closed, an idle connection closed silently; a head
    that arrived in time, its body still coming, is the body's read timeout's (the middleware)."""
    from service import protocol as module

    monkeypatch.setattr(module, "HEAD_TIMEOUT_S", 0.05)
    _app, connect = _served(monkeypatch)

    async def main():
        slow, idle, in_time = connect(), connect(), connect()
        slow[0].data_received(b"GET /healthz HTTP/1.1\r\nHost: x\r\nX-Slow: ")
        in_time[0].data_received(b"POST /plan HTTP/1.1\r\nHost: x\r\nContent-Type: "
                                 b"application/json\r\nContent-Length: 100\r\n\r\n{")
        await asyncio.sleep(0.2)
        outcome = [(transport.written, transport.closed) for _p, transport, _s in
                   (slow, idle, in_time)]
        for protocol, _transport, state in (slow, idle, in_time):
            protocol.connection_lost(None)
            await asyncio.gather(*state.tasks)
        return outcome

    (slow, slow_closed), (idle, idle_closed), (in_time, in_time_closed) = asyncio.run(main())
    status, headers, body = _answer(slow)
    assert (status, slow_closed, headers["content-type"]) == (408, True, "application/json")
    assert json.loads(body)["error"]["field"] == "headers"
    assert (idle, idle_closed) == (b"", True)
    assert (in_time, in_time_closed) == (b"", False)


def test_a_half_closed_connection_still_gets_its_answer(monkeypatch):
    """A client that shuts down its write side after a whole request gets the answer, then the
    connection closes; a half-close inside a head closes it at once."""
    _app, connect = _served(monkeypatch)

    async def main():
        protocol, transport, state = connect()
        protocol.data_received(b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n")
        kept = protocol.eof_received()
        await asyncio.gather(*state.tasks)
        partial, _transport, _state = connect()
        partial.data_received(b"GET /healthz HTTP/1.1\r\nHo")
        return kept, transport, partial.eof_received()

    kept, transport, partial = asyncio.run(main())
    assert kept is True and partial is None
    status, _headers, body = _answer(transport.written)
    assert (status, json.loads(body)["status"], transport.closed) == (200, "ok", True)


def test_a_closed_connection_lingers_reading_what_the_client_still_sends(monkeypatch):
    """After an answer that ends the connection (here a 413 to a declared body over the limit,
    before the body), the write side is shut and what still arrives is dropped until LINGER_S:
    closed at once, the kernel would reset the connection over the unread body, and a client
    still sending it would lose the answer."""
    from service import protocol as module

    monkeypatch.setattr(module, "LINGER_S", 0.05)
    _app, connect = _served(monkeypatch, max_body_bytes=1000)

    class Shuttable(Transport):
        def __init__(self) -> None:
            super().__init__()
            self.eof = False

        def can_write_eof(self) -> bool:
            return True

        def write_eof(self) -> None:
            self.eof = True

    async def main():
        protocol, transport, state = connect(Shuttable())
        protocol.data_received(b"POST /plan HTTP/1.1\r\nHost: x\r\nContent-Type: application/json"
                               b"\r\nContent-Length: 5000\r\n\r\n" + b" " * 1000)
        await asyncio.gather(*state.tasks)
        answered = (transport.written, transport.eof, transport.closed)
        protocol.data_received(b" " * 4000)         # the rest of the body: dropped
        await asyncio.sleep(0.2)
        return answered, transport

    (written, eof, closed), transport = asyncio.run(main())
    assert _answer(written)[0] == 413 and eof and not closed
    assert transport.written == written and transport.closed      # nothing more, then closed
