"""min_jerk and jerk_limited with the dynamic limits as rows of their NLPs, against what they did
before: the kinematic plan slowed down uniformly until it keeps the limits.

    python -m benchmarks.load_rows [--calls 5]

For each case (``tests/planning/optimisation/test_load_rows.py``: paper-digging with 450 kg, a
0.3 m cut in soil I with 200 kg, a joint move with 450 kg) and method: the planned duration, the
kinematic plan stretched to the dynamic limits (the least uniform factor, by bisection on the
test's independent oracle: Pinocchio's RNEA on the URDF, the simulator's soil law, friction and
valve functions), the peak force and valve ratios of the returned plan by that oracle on samples
20 times denser than the plan's (1 = at the limit), and the warm planner time (median of
``--calls``) with the rows and with ``dynamic_limits`` off (the kinematic plan alone).
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

from planning.machine.catalog import MachineCatalog
from planning.planners import plan
from planning.planners.problem import PlanProblem, RodLimits
from tests.planning.optimisation.test_load_rows import (CASES, old_stretched_duration,
                                                       oracle_ratios)


def _warm(problem, method, calls: int) -> float:
    plan(problem, method)
    walls = []
    for _ in range(calls):
        started = time.perf_counter()
        plan(problem, method)
        walls.append(time.perf_counter() - started)
    return statistics.median(walls) * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=5)
    arguments = parser.parse_args()
    machine = MachineCatalog().get("boreks2201")
    print("| case | method | T planned (s) | T kinematic plan stretched (s) | shorter by | peak "
          "force ratio boom / stick / bucket | peak valve ratio | warm planner p50 (ms) | "
          "dynamics off p50 (ms) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for case, (path, load) in CASES.items():
        for method in ("min_jerk", "jerk_limited"):
            problem = PlanProblem(machine, path, RodLimits.of(machine), load=load)
            result = plan(problem, method)
            dense = plan(dataclasses.replace(problem, sample_time=problem.sample_time / 20,
                                             max_samples=10**7), method)
            j = dense.joints
            force, valve = oracle_ratios(machine, load, j.q, j.qd, j.qdd)
            old = old_stretched_duration(problem, method)
            warm = _warm(problem, method, arguments.calls)
            off = _warm(dataclasses.replace(problem, dynamic_limits=False), method,
                        arguments.calls)
            print(f"| {case} | {method} | {result.duration:.4f} | {old:.4f} | "
                  f"{1 - result.duration / old:.1%} | "
                  f"{' / '.join(f'{r:.4f}' for r in force.max(axis=0))} | "
                  f"{' / '.join(f'{r:.4f}' for r in valve.max(axis=0))} | {warm:.0f} | "
                  f"{off:.0f} |", flush=True)


if __name__ == "__main__":
    main()
