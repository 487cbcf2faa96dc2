"""Timing helpers shared by the benchmark scripts."""

from __future__ import annotations

import os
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


def interleaved_ms(calls: list[Callable[[], object]], rounds: int,
                   clock: Callable[[], float] = time.perf_counter) -> list[float]:
    """Median time (ms) of each call over ``rounds`` rounds that run every call once in turn
    (after one warm-up round): a busy machine slows them alike. ``clock``: wall time by
    default; ``time.thread_time`` for this thread's CPU time, which the other processes on a
    loaded machine do not add to."""
    for call in calls:
        call()
    samples = [[] for _ in calls]
    for _ in range(rounds):
        for call, times in zip(calls, samples):
            started = clock()
            call()
            times.append(clock() - started)
    return [statistics.median(times) * 1e3 for times in samples]


def percentile(values: list[float], q: float) -> float:
    """The q-quantile (0..1) of ``values`` by rank (nan when empty)."""
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))] if ordered else float("nan")


def _descendants(pid: int) -> list[int]:
    """Process ids of ``pid``'s children, their children, and so on (Linux ``/proc``)."""
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as stat:
                    parent = int(stat.read().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(parent, []).append(int(entry))
    found, stack = [], [pid]
    while stack:
        for child in children.get(stack.pop(), []):
            found.append(child)
            stack.append(child)
    return found


def _cpu_seconds(pids: list[int]) -> float:
    """User and system CPU time (s) of the processes ``pids`` (those still alive)."""
    total = 0.0
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat") as stat:
                fields = stat.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    return total


def wait_until_idle(window_s: float = 1.0, busy_fraction: float = 0.05, windows: int = 2,
                    timeout_s: float = 600.0) -> float:
    """Wait until this process's child processes (a server started by the benchmark, its worker
    processes) together use under ``busy_fraction`` of a core for ``windows`` windows of
    ``window_s`` in a row, at most ``timeout_s``: seconds waited. A server answers ``/readyz``
    while its spare workers still start and warm up (about 11 CPU-s
    on the Boreks 2201): a timing taken then measures the warm-up's competition for the
    cores, not the request. Linux only (``/proc``)."""
    started = time.perf_counter()
    quiet = 0
    while quiet < windows and time.perf_counter() - started < timeout_s:
        before = _cpu_seconds(_descendants(os.getpid()))
        time.sleep(window_s)
        used = _cpu_seconds(_descendants(os.getpid())) - before
        quiet = quiet + 1 if used < busy_fraction * window_s else 0
    return time.perf_counter() - started
