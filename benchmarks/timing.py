"""Timing helpers shared by the benchmark scripts."""

from __future__ import annotations

import statistics
import time
from typing import Callable


def timed(call: Callable[[], object], calls: int) -> list[float]:
    """Wall times (s) of ``calls`` runs of ``call`` after one warm-up run."""
    call()
    samples = []
    for _ in range(calls):
        started = time.perf_counter()
        call()
        samples.append(time.perf_counter() - started)
    return samples


def median_ms(call: Callable[[], object], calls: int) -> float:
    """Median wall time (ms) of ``calls`` runs after one warm-up run."""
    return statistics.median(timed(call, calls)) * 1e3


def interleaved_ms(calls: list[Callable[[], object]], rounds: int) -> list[float]:
    """Median wall time (ms) of each call over ``rounds`` rounds that run every call once in
    turn (after one warm-up round): a busy machine slows them alike."""
    for call in calls:
        call()
    samples = [[] for _ in calls]
    for _ in range(rounds):
        for call, times in zip(calls, samples):
            started = time.perf_counter()
            call()
            times.append(time.perf_counter() - started)
    return [statistics.median(times) * 1e3 for times in samples]


def percentile(values: list[float], q: float) -> float:
    """The q-quantile (0..1) of ``values`` by rank (nan when empty)."""
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))] if ordered else float("nan")
