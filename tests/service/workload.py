"""Work for the worker-process tests: module-level, so that a worker process can import it."""

import os
import time


def overrun(budget_s: float) -> int:
    """Sleep 5 s past the budget it is given (s); the worker's pid if it ever returns."""
    time.sleep(budget_s + 5.0)
    return os.getpid()


def pid(_budget_s: float) -> int:
    return os.getpid()
