"""Admission of work requests before their bodies are read or parsed.

A burst of heavy requests used to be read, parsed, routed and validated one by one before the
worker lane found its queue full: hundreds of milliseconds of event loop per hundred requests,
during which ``/healthz`` waited too. The gate counts the work requests inside the service (a
``POST`` to ``/plan``, ``/simulate`` or ``/kinematics``, from the end of its body to its answer)
and, when they already fill both lanes' capacity (running and waiting, ``Executor.capacity``),
answers the next one 503 ``overloaded`` with ``Retry-After`` at once: before its body is read,
before routing, from bytes made once. It is checked again once the body is in, so a client that
sends its body slowly never holds a place while it does. The lanes still shed by their own queue
limits behind the gate: the gate only keeps the work that reaches them bounded.

One gate per web process, used from its event loop only (no lock). Under uvicorn with
``service.protocol:ServiceProtocol`` the app's gate is the process's ``active`` one (from the
lifespan's start to its end), and a full gate's sheds are answered in the protocol, before an
ASGI task exists (``protocol_shed``, set by the middleware that knows the rules that come first).
"""

from __future__ import annotations

import json
from typing import Callable, Optional

from service.errors import error_body

WORK_PATHS = frozenset({"/plan", "/simulate", "/kinematics"})
"""Paths whose ``POST`` is work for the executor's lanes."""


class Admission:
    """At most ``capacity`` work requests inside at once; the shed answer made once."""

    WORK_PATHS = WORK_PATHS

    def __init__(self, capacity: int, retry_after_s: int) -> None:
        self.capacity = capacity
        self.inside = 0
        payload = json.dumps(error_body(
            "overloaded", f"{capacity} requests are already running or waiting; retry in "
            f"{retry_after_s} s", field="method", limit=capacity)).encode()
        self.shed_answer = (503, payload, [(b"retry-after", str(retry_after_s).encode())])
        """(status, JSON bytes, extra headers) of a shed request."""
        self.protocol_shed: Optional[Callable[[str, list], Optional[bytes]]] = None
        """(path, raw header pairs) -> the whole HTTP answer of a shed request, or None when the
        request must go on to the app (not a work path, refused first for another reason)."""

    @staticmethod
    def gates(method: str, path: str) -> bool:
        return method == "POST" and path in WORK_PATHS

    def full(self) -> bool:
        return self.inside >= self.capacity

    def enter(self) -> bool:
        """Take a place (False, and none taken, when full)."""
        if self.inside >= self.capacity:
            return False
        self.inside += 1
        return True

    def leave(self) -> None:
        self.inside -= 1


active: Admission | None = None
"""The gate of the app this process serves (set by its lifespan), for ``service/protocol.py``."""
