"""Work for the worker-process tests: module-level, so that a worker process can import it."""

import os
import time


def overrun(budget_s: float) -> int:
    """Sleep 5 s past the budget it is given (s); the worker's pid if it ever returns."""
    time.sleep(budget_s + 5.0)
    return os.getpid()


def pid(_budget_s: float) -> int:
    return os.getpid()


STEP_S = 0.25
"""s: one step of ``slow_warm_up``."""
steps_done = 0


def slow_warm_up(steps: int, step_s: float = STEP_S):
    """A warm-up of ``steps`` steps of ``step_s`` s each (``worker.warm_between_tasks``)."""
    global steps_done
    for _ in range(steps):
        time.sleep(step_s)
        steps_done += 1
        yield steps_done


def warm_up_progress(_budget_s: float) -> int:
    """How many steps of ``slow_warm_up`` this worker has run."""
    return steps_done
