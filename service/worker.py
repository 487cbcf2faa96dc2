"""A worker process: ``python -m service.worker``, run by ``execution.WorkerPool``.

It reads tasks from stdin and writes replies to stdout, one pickled frame each (an 8-byte length,
then the pickle): a task is ``(function, args, max_rss_mb)``, a reply ``(ok, value, retiring,
seconds)`` with ``value`` the result or the exception raised and ``seconds`` the time the
function ran. After a task that left its resident memory
above ``max_rss_mb`` it says it is retiring and exits, so that the pool starts a fresh one (freed
solver memory is not always returned to the OS). A plain subprocess, not multiprocessing: it never
re-imports the parent's main module, so the service also runs from a plain script or a notebook.

A fresh worker warms up between tasks (``warm_between_tasks``): it takes requests as soon as its
libraries are loaded, and runs the next warm-up step only while no task is waiting, so a
replaced worker never holds its lane for the whole warm-up (a request waits for one step at
most). Where the pool keeps a spare, no serving worker warms at all: the spare warms (it has no
tasks) and, once it is done (``warm_up_done``), takes the place of a serving worker that
started cold, which warms in turn as the next spare (``execution.WorkerPool``): no request
waits behind a step.
"""

from __future__ import annotations

import os
import logging
import pickle
import select
import signal
import struct
import sys
import time
from collections.abc import Callable, Iterator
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
    worker gets, so that its first request does not pay for it. Not the ``toppra`` library: the
    planner's passes are its own (``planning.planners.controllable_sets``), toppra only their test
    and benchmark reference."""
    import service.work  # noqa: F401
    import casadi  # noqa: F401

    return True


_warming: Iterator | None = None
"""The warm-up steps still to run between tasks (None: none)."""


def warm_between_tasks(steps: Callable[..., Iterator], *args) -> bool:
    """Load the libraries now, and run ``steps(*args)`` (an iterator: a step per item) one step
    at a time whenever no task is waiting."""
    global _warming
    load_libraries()
    _warming = iter(steps(*args))
    return True


def warm_up_done() -> bool:
    """Whether this worker has run every step of its warm-up (``warm_between_tasks``)."""
    return _warming is None


IDLE_BEFORE_WARMING_S = 0.1
"""s a worker waits for its next task before it runs a warm-up step: the pool hands a queued
request over only after the reply to the last one, so without the wait every queued request
would wait behind a step."""


def _warm_while_idle(tasks) -> None:
    """Warm-up steps until they are done or a task arrives on ``tasks`` (an unbuffered pipe),
    each after ``IDLE_BEFORE_WARMING_S`` without one."""
    global _warming
    while (_warming is not None
           and not select.select([tasks], [], [], IDLE_BEFORE_WARMING_S)[0]):
        try:
            next(_warming)
        except StopIteration:
            _warming = None
        except Exception:  # noqa: BLE001 - a failed warm-up costs speed, never the worker
            logging.getLogger("backhoe.service").exception("a worker warm-up step failed")
            _warming = None


def _picklable(error: BaseException) -> BaseException:
    try:
        pickle.loads(pickle.dumps(error))
        return error
    except Exception:
        return RuntimeError(f"{type(error).__name__}: {error}")


def main() -> None:
    replies = os.fdopen(os.dup(1), "wb")
    os.dup2(2, 1)           # whatever the work prints goes to stderr, not into the replies
    tasks = os.fdopen(os.dup(0), "rb", buffering=0)   # unbuffered: select sees what waits
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # Ctrl-C is the web process's: it stops us
    try:
        os.nice(WORKER_NICENESS)
    except OSError:         # not permitted here: run at normal priority
        pass
    while True:
        _warm_while_idle(tasks)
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
        try:
            write_frame(replies, (*reply, retiring, seconds))
        except BrokenPipeError:     # the pool is gone (shut down): nobody waits for the reply
            return
        if retiring:
            return


if __name__ == "__main__":
    # Run as the imported module, not as __main__: the tasks' functions are pickled by their
    # module's name, and ``warm_between_tasks`` must set the warm-up state the loop reads.
    from service.worker import main as imported_main
    sys.exit(imported_main())
