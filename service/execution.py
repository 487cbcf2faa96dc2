"""Running CPU-bound work off the event loop, bounded in concurrency and in time.

Work runs in worker threads in two lanes: ``fast`` (closed-form plans, kinematics: milliseconds)
and ``heavy`` (optimisers and simulations: tens of milliseconds to seconds), each with its own
concurrency limit, so a queue of heavy requests never delays the fast ones. Each operation has a
wall-time budget: the optimisers and the simulator check it themselves and stop (freeing their
thread), and the request is answered with a 503 as soon as the budget plus a grace period has
passed, whatever the thread is doing.
"""

from __future__ import annotations

import time
from typing import Any, Callable

import anyio
from anyio.to_thread import run_sync

from planning.errors import BudgetExceeded, PlanningError
from service.metrics import Metrics

GRACE_S = 1.0
"""Seconds past the budget before the request is answered 503 regardless."""

HEAVY_METHODS = frozenset({"toppra", "min_jerk", "simulate"})
"""Methods that run in the heavy lane."""


class Executor:
    """Runs blocking work in bounded thread pools, timing it and counting its failures."""

    def __init__(self, concurrency: int, metrics: Metrics) -> None:
        self.lanes = {"fast": anyio.CapacityLimiter(max(1, concurrency)),
                      "heavy": anyio.CapacityLimiter(max(1, concurrency // 2))}
        self.metrics = metrics

    async def run(self, operation: str, method: str, budget_s: float,
                  work: Callable[[], Any]) -> Any:
        lane = self.lanes["heavy" if method in HEAVY_METHODS else "fast"]
        started = time.perf_counter()
        try:
            with anyio.fail_after(budget_s + GRACE_S):
                return await run_sync(work, limiter=lane, abandon_on_cancel=True)
        except TimeoutError:
            self.metrics.failures.labels(operation, method, "BudgetExceeded").inc()
            raise BudgetExceeded(f"{operation} with {method} ran past its {budget_s} s budget",
                                 field="method", value=method, limit=budget_s) from None
        except PlanningError as exc:
            self.metrics.failures.labels(operation, method, type(exc).__name__).inc()
            raise
        finally:
            self.metrics.solves.labels(operation, method).observe(time.perf_counter() - started)
