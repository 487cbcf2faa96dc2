"""Minimum-jerk solve times: the first (cold) call with its one-time solver build, then warm calls.

    python -m benchmarks.min_jerk_speed [--calls 20] [--cpu]

Prints a table: case, duration mode, planned T, Ipopt iterations, the cold call and its build
time, and the median / p90 / fastest of ``--calls`` warm calls (the same problem again, the built
solver reused), for joint waypoints, a joint-space path and the presets' Cartesian paths (through
the planner, as `/plan` runs them). Everything in one process; the first row also pays for the
linkage's derivative stack, built once per machine. ``--cpu``: the process's CPU time
(``time.process_time``) instead of wall time, steadier on a machine loaded by other jobs.
"""

from __future__ import annotations

import argparse
import statistics
import time

import casadi as ca
import numpy as np

from planning.machine.catalog import MachineCatalog
from planning.optimisation import solve_joint_min_jerk, solve_path_min_jerk
from planning.planners import plan
from planning.planners.problem import JointPath, PlanProblem, RodLimits

TWO = np.radians([[0.0, -90.0, -60.0], [20.0, -60.0, -20.0]])
THREE = np.radians([[0.0, -90.0, -60.0], [20.0, -60.0, -20.0], [-10.0, -100.0, -90.0]])
BULGE = np.array([0.15, -0.10, 0.20])


def curved_path(s):
    """From TWO[0] to TWO[1] in joint space, bulging by BULGE rad half way."""
    return ca.vertcat(*[TWO[0, j] + (TWO[1, j] - TWO[0, j]) * s + BULGE[j] * ca.sin(np.pi * s)
                        for j in range(3)])


def cases(machine):
    quintic = {name: plan(PlanProblem(machine=machine, path=JointPath(w),
                                      limits=RodLimits.of(machine)), "quintic").duration
               for name, w in (("two", TWO), ("three", THREE))}
    return [
        ("joint, 2 waypoints", "free", lambda: solve_joint_min_jerk(machine, TWO)),
        ("joint, 2 waypoints", f"{quintic['two']:.3f} s",
         lambda: solve_joint_min_jerk(machine, TWO, duration=quintic["two"])),
        ("joint, 3 waypoints", "free", lambda: solve_joint_min_jerk(machine, THREE)),
        ("joint, 3 waypoints", f"{quintic['three']:.3f} s",
         lambda: solve_joint_min_jerk(machine, THREE, duration=quintic["three"])),
        ("path, curved", "free", lambda: solve_path_min_jerk(machine, curved_path)),
        ("path, curved", "2.000 s", lambda: solve_path_min_jerk(machine, curved_path,
                                                                duration=2.0)),
    ]


def preset_cases(machine):
    """The presets' Cartesian paths through the planner (the time law s(t) along the exact
    inverse kinematics of the path), as `/plan` runs them without HTTP."""
    from application.convert import plan_problem
    from application.scenarios import scenario_request, scenarios
    from application.schemas.plan import PlanRequest
    from service.settings import Settings

    settings = Settings.from_environment()
    rows = []
    for name in scenarios():
        request = scenario_request(name)
        problem = plan_problem(PlanRequest.model_validate({**request, "method": "min_jerk"}),
                               machine, settings)
        rows.append((f"{name} (path)", "free", lambda problem=problem: _PlanRow(
            plan(problem, "min_jerk"))))
    return rows


class _PlanRow:
    """A planner result read like a ``MinJerkResult`` for the table."""

    def __init__(self, result) -> None:
        solver = result.diagnostics.solver
        self.duration = result.duration
        self.iterations = sum(entry.iterations for entry in solver)
        self.build_time = sum(entry.build_time for entry in solver)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--calls", type=int, default=20)
    parser.add_argument("--cpu", action="store_true", help="CPU time, not wall time")
    args = parser.parse_args()
    clock = time.process_time if args.cpu else time.perf_counter
    machine = MachineCatalog().get("boreks2201")
    print(f"{'case':24s} {'duration':>9s} {'T (s)':>7s} {'iter':>5s} {'cold (ms)':>10s} "
          f"{'build (ms)':>11s} {'warm p50 (ms)':>14s} {'p90 (ms)':>9s} {'min (ms)':>9s}")
    for name, mode, call in cases(machine) + preset_cases(machine):
        start = clock()
        first = call()
        cold = clock() - start
        warm = []
        for _ in range(args.calls):
            start = clock()
            result = call()
            warm.append(clock() - start)
        warm.sort()
        print(f"{name:24s} {mode:>9s} {result.duration:7.3f} {result.iterations:5d} "
              f"{cold * 1e3:10.0f} {first.build_time * 1e3:11.0f} "
              f"{statistics.median(warm) * 1e3:14.1f} {warm[int(0.9 * len(warm))] * 1e3:9.1f} "
              f"{warm[0] * 1e3:9.1f}")


if __name__ == "__main__":
    main()
