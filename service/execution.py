"""Running CPU-bound work off the event loop, bounded in concurrency and in time.

Two lanes. Fast work (closed-form plans, kinematics: milliseconds) runs in threads of the web
process, at most ``concurrency`` at once. Heavy work (optimisers and simulations: tens of
milliseconds to seconds) runs in worker processes at a lower OS priority, at most
``concurrency // 2`` (at least 1) at once: their long stretches of C code holding the GIL then
never stall the event loop, and the OS serves /healthz and the fast lane first when the cores
are busy. Each operation has a wall-time budget: the optimisers and the simulator check it
themselves and stop (freeing their worker), and the request is answered with a 503 as soon as
the budget plus a grace period has passed, whatever the worker is doing.
"""

from __future__ import annotations

import asyncio
import multiprocessing
import os
import signal
import time
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Callable

import anyio
from anyio.to_thread import run_sync

from planning.errors import BudgetExceeded, PlanningError
from service.metrics import Metrics

GRACE_S = 1.0
"""Seconds past the budget before the request is answered 503 regardless."""

HEAVY_METHODS = frozenset({"toppra", "min_jerk", "jerk_limited", "simulate"})
"""Methods whose work runs in worker processes."""

WORKER_NICENESS = 10
"""How much lower the worker processes' OS priority is than the web process's."""


def _start_worker() -> None:
    """Lower the worker's priority; leave Ctrl-C to the web process, which stops the workers."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        os.nice(WORKER_NICENESS)
    except OSError:  # not permitted here: run at normal priority
        pass


class WorkerLost(PlanningError):
    """A worker process died mid-request (killed, out of memory); the pool is restarted."""


class Executor:
    """Runs blocking work in a bounded thread pool or a worker-process pool, timing it and
    counting its failures."""

    def __init__(self, concurrency: int, metrics: Metrics) -> None:
        self.threads = anyio.CapacityLimiter(max(1, concurrency))
        self.process_count = max(1, concurrency // 2)
        self.metrics = metrics
        self._processes: ProcessPoolExecutor | None = None

    @property
    def processes(self) -> ProcessPoolExecutor:
        """The worker processes, started on first use."""
        if self._processes is None:
            self._processes = ProcessPoolExecutor(
                max_workers=self.process_count, initializer=_start_worker,
                mp_context=multiprocessing.get_context("spawn"))
        return self._processes

    def close(self) -> None:
        """Stop the worker processes (running work is abandoned)."""
        if self._processes is not None:
            workers = list(getattr(self._processes, "_processes", {}).values())
            self._processes.shutdown(wait=False, cancel_futures=True)
            for worker in workers:
                worker.terminate()
            for worker in workers:  # reaped, so their queues and semaphores are released
                worker.join(timeout=5)
            self._processes = None

    async def run(self, operation: str, method: str, budget_s: float,
                  work: Callable[[], Any]) -> Any:
        """``work()`` in a thread of this process."""
        return await self._timed(operation, method, budget_s,
                                 lambda: run_sync(work, limiter=self.threads,
                                                  abandon_on_cancel=True))

    async def run_in_process(self, operation: str, method: str, budget_s: float,
                             function: Callable, *args) -> Any:
        """``function(*args)`` in a worker process (function and arguments must pickle)."""
        try:
            future = self.processes.submit(function, *args)
            return await self._timed(operation, method, budget_s,
                                     lambda: asyncio.wrap_future(future))
        except BrokenProcessPool:
            self.close()
            self.metrics.failures.labels(operation, method, "WorkerLost").inc()
            raise WorkerLost(f"the worker process running this {operation} stopped; the pool "
                             "has been restarted: retry the request", field="method",
                             value=method) from None

    async def _timed(self, operation: str, method: str, budget_s: float, start) -> Any:
        started = time.perf_counter()
        try:
            with anyio.fail_after(budget_s + GRACE_S):
                return await start()
        except TimeoutError:
            self.metrics.failures.labels(operation, method, "BudgetExceeded").inc()
            raise BudgetExceeded(f"{operation} with {method} ran past its {budget_s} s budget",
                                 field="method", value=method, limit=budget_s) from None
        except PlanningError as exc:
            self.metrics.failures.labels(operation, method, type(exc).__name__).inc()
            raise
        finally:
            self.metrics.solves.labels(operation, method).observe(time.perf_counter() - started)
