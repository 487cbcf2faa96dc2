"""A worker process: ``python -m service.worker``, run by ``execution.WorkerPool``.

It reads tasks from stdin and writes replies to stdout, one pickled frame each (an 8-byte length,
then the pickle): a task is ``(function, args, max_rss_mb)``, a reply ``(ok, value, retiring,
seconds)`` with ``value`` the result or the exception raised and ``seconds`` the time the
function ran. After a task that left its resident memory
above ``max_rss_mb`` it says it is retiring and exits, so that the pool starts a fresh one (freed
solver memory is not always returned to the OS). A plain subprocess, not multiprocessing: it never
re-imports the parent's main module, so the service also runs from a plain script or a notebook.
"""

from __future__ import annotations

import os
import pickle
import signal
import struct
import sys
import time
from typing import BinaryIO

HEADER = struct.Struct("!Q")
WORKER_NICENESS = 10
"""How much lower the worker processes' OS priority is than the web process's."""


def write_frame(stream: BinaryIO, value) -> None:
    data = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(HEADER.pack(len(data)) + data)
    stream.flush()


def read_frame(stream: BinaryIO):
    """The next frame's value; ``EOFError`` when the other end is gone."""
    header = _read_exactly(stream, HEADER.size)
    return pickle.loads(_read_exactly(stream, HEADER.unpack(header)[0]))


def _read_exactly(stream: BinaryIO, size: int) -> bytes:
    parts, left = [], size
    while left:
        part = stream.read(left)
        if not part:
            raise EOFError("the other end closed the pipe")
        parts.append(part)
        left -= len(part)
    return b"".join(parts)


def resident_mb() -> float:
    """This process's resident memory, MB."""
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6


def load_libraries() -> bool:
    """Import what the work needs (planning, the solvers' libraries): the least warm-up a fresh
    worker gets, so that its first request does not pay for it."""
    import service.work  # noqa: F401
    import toppra  # noqa: F401
    import casadi  # noqa: F401

    return True


def _picklable(error: BaseException) -> BaseException:
    try:
        pickle.loads(pickle.dumps(error))
        return error
    except Exception:
        return RuntimeError(f"{type(error).__name__}: {error}")


def main() -> None:
    replies = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)           # whatever the work prints goes to stderr, not into the replies
    tasks = os.fdopen(os.dup(0), "rb")
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # Ctrl-C is the web process's: it stops us
    try:
        os.nice(WORKER_NICENESS)
    except OSError:         # not permitted here: run at normal priority
        pass
    while True:
        try:
            function, args, max_rss_mb = read_frame(tasks)
        except EOFError:
            return
        started = time.perf_counter()
        try:
            reply = (True, function(*args))
        except Exception as error:  # noqa: BLE001 - every failure goes back to the caller
            reply = (False, _picklable(error))
        seconds = time.perf_counter() - started
        retiring = resident_mb() > max_rss_mb
        write_frame(replies, (*reply, retiring, seconds))
        if retiring:
            return


if __name__ == "__main__":
    sys.exit(main())
