"""Running CPU-bound work off the event loop, bounded in concurrency, in queue length and in time.

All planning, kinematics and simulation runs in worker processes (``service/worker.py``) at a
lower OS priority, never in the web process: pydantic, numpy and the solvers hold the GIL for
stretches of C code, and in a thread of the web process they stalled the event loop
(``/healthz``) as much as the loop's own work would. Two lanes of ``concurrency // 2`` worker
processes each (at least 1), so that slow work never queues fast work behind it:

- Fast: closed-form plans through at most ``FAST_LANE_WAYPOINTS`` waypoints and kinematics
  (milliseconds to a few hundred).
- Heavy: optimisers, simulations, larger closed-form plans, and large bodies
  (``service/body.py``).

The budget bounds the work itself: the optimisers and the simulator check it and stop, and a
worker still busy ``GRACE_S`` past its request's deadline is killed and replaced. A request
therefore ends, and frees its worker, within budget + ``GRACE_S`` of its arrival (the budget
starts when the request arrives: reading, parsing and waiting for a worker count against it; a
request still waiting at its deadline is answered then).

Each lane lets at most ``queue_limit`` requests wait; one more is answered 503 ``overloaded`` at
once, with ``Retry-After``. Each lane keeps one spare worker process started and warm: a worker
killed for overrunning its budget, lost mid-request (a 503 ``worker_lost``) or dead while idle
is replaced by the spare at once, and a new spare starts in the background, so one overrunning
request does not take its lane down for a worker's start-up (seconds, minutes on a loaded
machine). A spare warms up while it waits (``worker.warm_between_tasks``); a serving worker
started without a warm spare to take its place starts cold (its libraries loaded, no warm-up
step: a request never waits behind one) and changes places with the spare once the spare has
warmed (``WorkerPool._promote``). Without spares a serving worker warms between its tasks.
"""

from __future__ import annotations

import atexit
import logging
import os
import queue
import subprocess
import sys
import threading
import time
from contextvars import ContextVar
from typing import Any, Callable

import anyio
from anyio.to_thread import run_sync

from planning.errors import BudgetExceeded, PlanningError
from service.metrics import Metrics
from service.refusals import ServiceError
from service.worker import (load_libraries, read_frame, warm_between_tasks, warm_up_done,
                            write_frame)

log = logging.getLogger("backhoe.service")

GRACE_S = 0.5
"""Seconds past a request's budget before it is answered 503 and its worker process killed."""

HEAVY_METHODS = frozenset({"toppra", "min_jerk", "jerk_limited", "simulate"})
"""Methods whose work always runs in the heavy lane."""

FAST_LANE_WAYPOINTS = 32
"""Most waypoints of a closed-form plan in the fast lane; more go to the heavy lane. At this size
the slowest closed-form plan takes about 0.2 s on a loaded 2-core machine
(``python -m benchmarks.hostile``), so the fast lane's queue stays short."""

RETRY_AFTER_S = 1
"""Seconds a shed request is told to wait before retrying."""

POLL_S = 0.01
"""Seconds between looks for an idle worker while a request waits for one."""


TIMING: ContextVar[dict | None] = ContextVar("backhoe_timing", default=None)
"""The current request's timings (s by name), which the middleware reports in
``Server-Timing``: ``work`` is the time the worker process spent in the request's function."""


class WorkerLost(ServiceError):
    """A worker process died mid-request (killed, out of memory); it has been replaced."""


class Overloaded(ServiceError):
    """Too many requests are already waiting in this lane (503 with ``Retry-After``)."""

    retry_after_s = RETRY_AFTER_S


class _Worker:
    """One ``python -m service.worker`` process and its pipes."""

    def __init__(self) -> None:
        # The worker must import this very package (a worktree, an editable install...).
        root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        environment = {**os.environ, "PYTHONPATH": os.pathsep.join(
            [root] + [p for p in sys.path if p])}
        # A session of its own: a terminal's Ctrl-C goes to the web process, which stops its
        # workers itself; a worker still starting (a spare) would die of it mid-import.
        self.process = subprocess.Popen(
            [sys.executable, "-m", "service.worker"], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, env=environment, start_new_session=True)

    def alive(self) -> bool:
        return self.process.poll() is None

    def call(self, function: Callable, args: tuple,
             max_rss_mb: float) -> tuple[bool, Any, bool, float]:
        """Run ``function(*args)`` there: (ok, result or exception, retiring, seconds it ran).
        ``EOFError`` if the process dies first."""
        try:
            write_frame(self.process.stdin, (function, args, max_rss_mb))
            return read_frame(self.process.stdout)
        except (OSError, ValueError):     # pipes closed by ``kill`` from another thread
            raise EOFError("the worker process is gone") from None

    def kill(self) -> None:
        if self.alive():
            self.process.kill()
        self.process.wait()
        for stream in (self.process.stdin, self.process.stdout):
            try:
                stream.close()
            except OSError:
                pass


def _taken(idle: queue.Queue):
    """Each worker idle in ``idle`` now, taken off it (the caller puts back what it keeps)."""
    for _ in range(idle.qsize()):
        try:
            yield idle.get_nowait()
        except queue.Empty:
            return


class WorkerPool:
    """``size`` worker processes, one task each at a time; dead, killed or retiring workers are
    replaced by fresh ones, which run ``warm`` (at least ``load_libraries``) before taking
    requests. Thread-safe and free of
    event-loop state, so one pool serves any loop (uvicorn's, or a TestClient's per request)."""

    RESTART_PAUSE_S = 1.0
    """Pause before replacing a worker that died while warming up (a broken environment would
    otherwise respawn it in a tight loop)."""

    def __init__(self, size: int, queue_limit: int, max_rss_mb: float,
                 warm: tuple[Callable, tuple] | None = None, spares: int = 1) -> None:
        self.size = size
        self.queue_limit = queue_limit
        self.max_rss_mb = max_rss_mb
        self.warm = warm
        self.spares = spares
        """Worker processes kept started beside the ``size`` serving ones, to replace one at
        once."""
        self._lock = threading.Lock()
        self._idle: queue.Queue[_Worker] = queue.Queue()
        self._workers: set[_Worker] = set()
        self._standby: list[_Worker] = []
        self._starting: set[_Worker] = set()
        """Spares still starting (killed too when the pool closes)."""
        self._promoting = False
        self._cold: set[_Worker] = set()
        """Serving workers started without their warm-up (``_warm_calls``), each to be
        replaced by a warm spare as soon as one is ready and it is idle (``_promote``)."""
        self._renewing = 0
        self._admitted = 0
        self._generation = 0
        self._started = False
        atexit.register(self.close)

    # -- life ------------------------------------------------------------------------------
    def start(self) -> None:
        """Start the workers (warming in the background) and the monitor that replaces dead
        idle ones. Idempotent; a closed pool starts afresh."""
        with self._lock:
            if self._started:
                return
            self._started = True
            generation = self._generation
        for _ in range(self.size):
            self._replace(None)
        if self.spares:
            threading.Thread(target=self._spares_when_ready, args=(generation,), daemon=True,
                             name="worker-spares").start()
        threading.Thread(target=self._watch, args=(generation,), daemon=True,
                         name="worker-monitor").start()

    def close(self) -> None:
        """Kill every worker (running work is abandoned)."""
        with self._lock:
            self._generation += 1
            self._started = False
            workers = list(self._workers) + self._standby + list(self._starting)
            self._workers.clear()
            self._standby = []
            self._starting = set()
            self._cold = set()
            self._idle = queue.Queue()
        for worker in workers:
            worker.kill()

    def status(self) -> dict:
        """Worker processes wanted, alive, being replaced or started, idle; ``ready`` when all
        are up with their libraries loaded (a fresh worker warms up between requests after
        that, ``worker.warm_between_tasks``)."""
        with self._lock:
            alive = sum(worker.alive() for worker in self._workers)
            renewing, started, idle = self._renewing, self._started, self._idle.qsize()
        return {"ready": started and alive == self.size and renewing == 0, "wanted": self.size,
                "alive": alive, "starting": renewing, "idle": idle}

    def _replace(self, worker: _Worker | None) -> None:
        """Retire ``worker`` (if any) and put a spare in its place at once, or (none ready)
        start a warmed replacement; off the calling thread."""
        with self._lock:
            if worker is not None:
                if worker not in self._workers:
                    return                  # already being replaced
                self._workers.discard(worker)
                self._cold.discard(worker)
            generation = self._generation
            spare = None
            while self._standby and spare is None:
                candidate = self._standby.pop()
                if candidate.alive():
                    spare = candidate
                    self._workers.add(spare)
            if spare is None:
                self._renewing += 1
        if worker is not None:
            threading.Thread(target=worker.kill, daemon=True, name="worker-kill").start()
        if spare is not None:
            self._idle.put(spare)
            self._start_spare(generation)
        else:
            threading.Thread(target=self._renew, args=(generation, False), daemon=True,
                             name="worker-renew").start()

    def _spares_when_ready(self, generation: int) -> None:
        """Start the spares once the serving workers are up (not competing with their start)."""
        while generation == self._generation and not self.status()["ready"]:
            time.sleep(0.1)
        for _ in range(self.spares):
            self._start_spare(generation)

    def _start_spare(self, generation: int, worker: _Worker | None = None) -> None:
        threading.Thread(target=self._renew, args=(generation, True, worker), daemon=True,
                         name="worker-spare").start()

    def _warm_calls(self) -> tuple[tuple[Callable, tuple], tuple[Callable, tuple]]:
        """(function, args) a fresh serving worker runs first, and a spare's. A warm-up run
        between tasks (``worker.warm_between_tasks``) in a pool with spares is not run by a
        serving worker: it starts cold, its spare warms (it has no tasks), and once the spare is
        done the two change places (``_promote``), so a request never waits behind a warm-up
        step (a solver's build or a compiled kernel's load: up to seconds, not to be cut short).
        Without spares a serving worker warms between its tasks (a request waits for one step
        at most)."""
        if self.warm is None:
            return (load_libraries, ()), (load_libraries, ())
        if self.spares and self.warm[0] is warm_between_tasks:
            return (load_libraries, ()), self.warm
        return self.warm, self.warm

    def _renew(self, generation: int, spare: bool, fresh: _Worker | None = None) -> None:
        """Start and warm a worker: a serving one (counted in ``_renewing`` until it is idle),
        or a ``spare`` for the standby list (``fresh``: a started worker to warm as one, listed
        in ``_starting`` by the caller)."""
        try:
            if generation != self._generation:
                if fresh is not None:
                    fresh.kill()
                return
            if fresh is None:
                fresh = _Worker()
                with self._lock:
                    if generation != self._generation:
                        fresh.kill()
                        return
                    if spare:
                        self._starting.add(fresh)
                    else:
                        self._workers.add(fresh)
            function, args = self._warm_calls()[1 if spare else 0]
            if not spare and self.warm is not None and function is not self.warm[0]:
                with self._lock:
                    self._cold.add(fresh)
            ok, value, _, _ = fresh.call(function, args, float("inf"))
            if not ok:
                log.error("worker warm-up failed: %r", value)
        except EOFError:
            pass
        finally:
            with self._lock:
                if spare:
                    self._starting.discard(fresh)
                else:
                    self._renewing -= 1
        if fresh is None or generation != self._generation:
            if fresh is not None:
                fresh.kill()
            return
        if not fresh.alive():
            log.error("a worker process died while starting; starting another")
            time.sleep(self.RESTART_PAUSE_S)
            if spare:
                self._start_spare(generation)
            else:
                self._replace(fresh)
            return
        if spare:
            with self._lock:
                if generation == self._generation:
                    self._standby.append(fresh)
                    return
            fresh.kill()
        else:
            self._idle.put(fresh)

    PROMOTE_POLL_S = 1.0
    """Seconds between asks whether a spare has finished its warm-up while a serving worker
    started cold (``_promote``)."""

    def _promote(self, generation: int) -> None:
        """If a spare has finished its warm-up, put it in the place of an idle serving worker
        that started cold, which then warms as the next spare. The spare is off the standby
        list while it is asked (an answer waits for its current warm-up step)."""
        try:
            with self._lock:
                if generation != self._generation or not self._cold or not self._standby:
                    return
                spare = self._standby.pop()
                self._starting.add(spare)
            try:
                ok, done, _, _ = spare.call(warm_up_done, (), float("inf"))
            except EOFError:
                ok = done = None
            with self._lock:
                self._starting.discard(spare)
            if ok is None:                  # it died: another spare
                spare.kill()
                self._start_spare(generation)
                return
            if ok and done:
                idle = self._idle
                for worker in _taken(idle):
                    with self._lock:
                        swap = (generation == self._generation and worker in self._cold
                                and worker in self._workers)
                        if swap:
                            self._workers.discard(worker)
                            self._cold.discard(worker)
                            self._workers.add(spare)
                            self._starting.add(worker)
                    if swap:
                        idle.put(spare)
                        self._start_spare(generation, worker)   # it warms, then stands by
                        return
                    idle.put(worker)
            with self._lock:            # not done, or no cold worker idle: back on standby
                if generation == self._generation:
                    self._standby.append(spare)
                    return
            spare.kill()
        finally:
            self._promoting = False

    def _watch(self, generation: int) -> None:
        """Replace workers that die while idle, before a request meets them, and have a warm
        spare take the place of a worker that started cold (``_promote``)."""
        next_ask = 0.0
        while generation == self._generation:
            time.sleep(0.2)
            idle = self._idle
            for worker in _taken(idle):
                if worker.alive():
                    idle.put(worker)
                else:
                    self._replace(worker)
            with self._lock:
                dead = [w for w in self._standby if not w.alive()]
                self._standby = [w for w in self._standby if w.alive()]
            for worker in dead:
                worker.kill()
                self._start_spare(generation)
            now = time.monotonic()
            if self._cold and self._standby and not self._promoting and now >= next_ask:
                next_ask, self._promoting = now + self.PROMOTE_POLL_S, True
                threading.Thread(target=self._promote, args=(generation,), daemon=True,
                                 name="worker-promote").start()

    # -- work ------------------------------------------------------------------------------
    async def _take(self, idle: queue.Queue, deadline: float) -> _Worker | None:
        """An idle live worker, waiting until ``deadline`` at most (None past it). Polled, so
        that a cancelled wait never holds a worker."""
        while True:
            try:
                worker = idle.get_nowait()
            except queue.Empty:
                if time.perf_counter() >= deadline:
                    return None
                await anyio.sleep(POLL_S)
                continue
            if worker.alive():
                return worker
            self._replace(worker)

    async def run(self, function: Callable, args: tuple, deadline: float) -> Any:
        """``function(*args, seconds left to the deadline)`` in a worker, answered by ``deadline``
        (perf_counter, s) +
        ``GRACE_S``: ``BudgetExceeded`` past it (the worker killed and replaced), ``Overloaded``
        when ``queue_limit`` requests already wait, ``WorkerLost`` if the worker dies."""
        self.start()
        idle = self._idle
        with self._lock:
            if self._admitted >= self.size + self.queue_limit:
                raise Overloaded(f"{self._admitted} requests are already running or waiting for "
                                 f"the {self.size} worker process(es); retry in "
                                 f"{RETRY_AFTER_S} s", field="method",
                                 limit=self.size + self.queue_limit)
            self._admitted += 1
        try:
            worker = await self._take(idle, deadline)
            if worker is None:
                raise TimeoutError
            finished = False
            try:
                with anyio.fail_after(max(0.0, deadline + GRACE_S - time.perf_counter())):
                    remaining = (max(0.0, deadline - time.perf_counter()),)
                    ok, value, retiring, seconds = await run_sync(
                        worker.call, function, args + remaining, self.max_rss_mb,
                        abandon_on_cancel=True)
                finished = True
                timing = TIMING.get()
                if timing is not None:
                    timing["work"] = timing.get("work", 0.0) + seconds
            except EOFError:
                self._replace(worker)
                raise WorkerLost("the worker process running this request stopped (killed or "
                                 "out of memory); it has been replaced: retry the request",
                                 field="method") from None
            finally:
                if not finished and worker.alive():   # overran: kill it, the thread then ends
                    self._replace(worker)
            if retiring:
                self._replace(worker)
            else:
                idle.put(worker)
            if not ok:
                raise value
            return value
        finally:
            with self._lock:
                self._admitted -= 1


class Executor:
    """Runs blocking work in the fast or the heavy lane's worker processes, timing it and
    counting its failures."""

    def __init__(self, concurrency: int, metrics: Metrics, *, queue_limit: int = 8,
                 max_rss_mb: float = 1500.0, spares: int = 1) -> None:
        self.queue_limit = queue_limit
        self.process_count = max(1, concurrency // 2)
        self.metrics = metrics
        self.pool = WorkerPool(self.process_count, queue_limit, max_rss_mb, spares=spares)
        """The heavy lane."""
        self.fast_pool = WorkerPool(self.process_count, queue_limit, max_rss_mb, spares=spares)

    def start(self, warm: tuple[Callable, tuple] | None) -> None:
        """Start the worker processes, the heavy lane's each running ``warm`` (function, args)
        first (the fast lane's only import the libraries)."""
        self.pool.warm = warm
        self.pool.start()
        self.fast_pool.start()

    def close(self) -> None:
        self.pool.close()
        self.fast_pool.close()

    def status(self) -> dict:
        """Both lanes' worker processes (``WorkerPool.status``), summed; ``ready`` when all are."""
        lanes = [self.pool.status(), self.fast_pool.status()]
        return {"ready": all(lane["ready"] for lane in lanes),
                **{key: sum(lane[key] for lane in lanes)
                   for key in ("wanted", "alive", "starting", "idle")}}

    @property
    def capacity(self) -> int:
        """Requests both lanes hold at most: running and waiting."""
        return 2 * (self.process_count + self.queue_limit)

    async def run_in_process(self, operation: str, method: str, budget_s: float,
                             function: Callable, *args, fast: bool = False,
                             arrived: float | None = None) -> Any:
        """``function(*args, seconds left of the budget)`` in a worker process of the heavy lane
        (the fast one if ``fast``); function and arguments must pickle. The budget starts when
        the request ``arrived`` (perf_counter, s; now if None): time spent reading, parsing and
        waiting for a worker counts against it."""
        deadline = (time.perf_counter() if arrived is None else arrived) + budget_s
        pool = self.fast_pool if fast else self.pool
        return await self._timed(operation, method, budget_s, deadline,
                                 lambda: pool.run(function, args, deadline))

    async def _timed(self, operation: str, method: str, budget_s: float, deadline: float,
                     start) -> Any:
        started = time.perf_counter()
        try:
            with anyio.fail_after(max(0.0, deadline + GRACE_S - started)):
                return await start()
        except TimeoutError:
            self.metrics.failures.labels(operation, method, "BudgetExceeded").inc()
            # The budget is what was overrun (``method`` may be an internal label: large_body).
            elapsed = time.perf_counter() - (deadline - budget_s)
            raise BudgetExceeded(f"the {operation} ran past its {budget_s:g} s budget "
                                 f"({elapsed:.3g} s since the request arrived)",
                                 field="budget_s", value=elapsed, limit=budget_s) from None
        except (PlanningError, ServiceError) as exc:
            self.metrics.failures.labels(operation, method, type(exc).__name__).inc()
            raise
        finally:
            self.metrics.solves.labels(operation, method).observe(time.perf_counter() - started)
