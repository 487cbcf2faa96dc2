"""Minimum-jerk solve times: the first (cold) call with its one-time solver build, then warm calls.

    python -m benchmarks.min_jerk_speed [--calls 20] [--cpu] [--presets] [--budget 10]

Prints a table: case, duration mode, planned T, Ipopt iterations, the cold call and its build
time, and the median / p90 / fastest of ``--calls`` warm calls (the same problem again, the built
solver reused), for joint waypoints, a joint-space path and the presets' Cartesian paths (through
the planner, as `/plan` runs them). Everything in one process; the first row also pays for the
linkage's derivative stack, built once per machine. ``--cpu``: the process's CPU time
(``time.process_time``) instead of wall time, steadier on a machine loaded by other jobs.
``--presets``: the presets' rows only. ``--budget``: the plans' time budget (s), the one-time
builds included (a loaded machine can take longer than the default 10 s to build a solver).
"""

from __future__ import annotations

import argparse
import dataclasses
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


def cases(machine, budget: float = 10.0):
    quintic = {name: plan(PlanProblem(machine=machine, path=JointPath(w),
                                      limits=RodLimits.of(machine)), "quintic").duration
               for name, w in (("two", TWO), ("three", THREE))}
    return [
        ("joint, 2 waypoints", "free",
         lambda: solve_joint_min_jerk(machine, TWO, budget_s=budget)),
        ("joint, 2 waypoints", f"{quintic['two']:.3f} s",
         lambda: solve_joint_min_jerk(machine, TWO, duration=quintic["two"],
                                      budget_s=budget)),
        ("joint, 3 waypoints", "free",
         lambda: solve_joint_min_jerk(machine, THREE, budget_s=budget)),
        ("joint, 3 waypoints", f"{quintic['three']:.3f} s",
         lambda: solve_joint_min_jerk(machine, THREE, duration=quintic["three"],
                                      budget_s=budget)),
        ("path, curved", "free", lambda: solve_path_min_jerk(machine, curved_path,
                                                             budget_s=budget)),
        ("path, curved", "2.000 s", lambda: solve_path_min_jerk(machine, curved_path,
                                                                duration=2.0, budget_s=budget)),
    ]


def preset_cases(machine, budget: float = 10.0):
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
        problem = dataclasses.replace(plan_problem(
            PlanRequest.model_validate({**request, "method": "min_jerk"}), machine, settings),
            budget_s=budget)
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
    parser.add_argument("--presets", action="store_true", help="the presets' rows only")
    parser.add_argument("--budget", type=float, default=10.0, help="plan budget (s)")
    args = parser.parse_args()
    clock = time.process_time if args.cpu else time.perf_counter
    machine = MachineCatalog().get("boreks2201")
    print(f"{'case':24s} {'duration':>9s} {'T (s)':>7s} {'iter':>5s} {'cold (ms)':>10s} "
          f"{'build (ms)':>11s} {'warm p50 (ms)':>14s} {'p90 (ms)':>9s} {'min (ms)':>9s}")
    rows = [] if args.presets else cases(machine, args.budget)
    for name, mode, call in rows + preset_cases(machine, args.budget):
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
