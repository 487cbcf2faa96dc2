"""Progress lines on stderr for long runs: one line per step, ``[3/12] simulating ...``."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """Counts steps out of ``total`` and prints each as it starts; ``done`` prints the wall
    time (s) since the first step."""

    def __init__(self, total: int, stream: TextIO | None = None) -> None:
        self.total = total
        self.count = 0
        self.stream = stream if stream is not None else sys.stderr
        self.started = time.perf_counter()

    def step(self, text: str) -> None:
        self.count += 1
        print(f"[{self.count}/{self.total}] {text} ...", file=self.stream, flush=True)

    def done(self, text: str = "done") -> None:
        elapsed = time.perf_counter() - self.started
        print(f"{text} in {elapsed:.1f} s", file=self.stream, flush=True)
