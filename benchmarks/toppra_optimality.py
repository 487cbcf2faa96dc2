"""TOPP-RA against the tests' independent phase-plane optimum, per path kind and limits.

    python -m benchmarks.toppra_optimality

One row per case of ``tests/planning/test_time_optimal_oracle.py``: our TOPP-RA duration, the
phase-plane integration's on 20,001 points (``tests/oracles.time_optimal_duration``, from the
oracles' own geometry), how much longer ours is, and toppra's final grid and refinement rounds;
then its random joint walks (``WALKS``: 12-100 waypoints, the phase plane on 40,001-100,001
points).
"""

from __future__ import annotations

from planning.machine.catalog import MachineCatalog
from planning.planners import plan
from planning.planners.problem import JointPath, PlanProblem, RodLimits
from tests.planning.test_time_optimal_oracle import (LIMITS, WALKS, oracle_duration, paths,
                                                     random_walk)


def main() -> None:
    machine = MachineCatalog().get("boreks2201")
    print(f"{'limits':13s} {'path':17s} {'TOPP-RA (s)':>11s} {'optimum (s)':>11s} "
          f"{'longer':>8s} {'grid':>5s} {'refined':>7s}")
    for case in sorted(LIMITS):
        limits = RodLimits.of(machine, **LIMITS[case])
        for kind, path in paths(machine).items():
            result = plan(PlanProblem(machine, path, limits), "toppra")
            optimum = oracle_duration(machine, path, limits)
            _row(case, kind, result, optimum)
    for walk in sorted(WALKS):
        count, seed, limits, points = WALKS[walk]
        path = JointPath(random_walk(machine, count, seed))
        limits = RodLimits.of(machine, **limits)
        result = plan(PlanProblem(machine, path, limits), "toppra")
        _row("joint walk", walk, result, oracle_duration(machine, path, limits, points))


def _row(case, kind, result, optimum) -> None:
    report = result.diagnostics.toppra[0]
    print(f"{case:13s} {kind:17s} {result.duration:11.4f} {optimum:11.4f} "
          f"{100 * (result.duration / optimum - 1):+7.3f}% {report.grid_points:5d} "
          f"{report.refinements:7d}")


if __name__ == "__main__":
    main()
