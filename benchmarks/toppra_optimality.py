"""TOPP-RA against the tests' independent phase-plane optimum, per path kind and limits.

    python -m benchmarks.toppra_optimality

One row per case of ``tests/planning/test_time_optimal_oracle.py``: our TOPP-RA duration, the
phase-plane integration's on 20,001 points (``tests/oracles.time_optimal_duration``, from the
oracles' own geometry), how much longer ours is, and toppra's final grid and refinement rounds;
then its random joint walks (``WALKS``: 12-100 waypoints, the phase plane on 40,001-100,001
points), random tip walks (``TIP_WALKS``: Cartesian splines through 12-30 waypoints) and the
cylinder-length waypoints (``CYLINDER_WAYPOINTS``, through the API's ``cylinders`` path).
"""

from __future__ import annotations

import numpy as np

from application.convert import plan_problem
from application.schemas.plan import PlanRequest
from application.settings import ApplicationSettings
from planning.machine.catalog import MachineCatalog
from planning.planners import plan
from planning.planners.problem import JointPath, PlanProblem, RodLimits
from tests.planning.test_time_optimal_oracle import (CYLINDER_WAYPOINTS, LIMITS, TIP_WALKS,
                                                     WALKS, joint_angles_by_bisection,
                                                     oracle_duration, paths, random_walk,
                                                     tip_walk_path)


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
    for label, walks, path_of in (("joint walk", WALKS, lambda c, s: JointPath(
            random_walk(machine, c, s))), ("tip walk", TIP_WALKS, lambda c, s: tip_walk_path(
                machine, c, s))):
        for walk in sorted(walks):
            count, seed, limits, points = walks[walk]
            path = path_of(count, seed)
            limits = RodLimits.of(machine, **limits)
            result = plan(PlanProblem(machine, path, limits), "toppra")
            _row(label, walk, result, oracle_duration(machine, path, limits, points))
    body = {"path": {"kind": "cylinders", "waypoints": CYLINDER_WAYPOINTS}, "method": "toppra",
            "limits": {"dynamics": False}}
    problem = plan_problem(PlanRequest.model_validate(body), machine, ApplicationSettings())
    joints = JointPath(joint_angles_by_bisection(machine, np.array(CYLINDER_WAYPOINTS)))
    _row("cylinders", "8 waypoints", plan(problem, "toppra"),
         oracle_duration(machine, joints, problem.limits, 80001))


def _row(case, kind, result, optimum) -> None:
    report = result.diagnostics.toppra[0]
    print(f"{case:13s} {kind:17s} {result.duration:11.4f} {optimum:11.4f} "
          f"{100 * (result.duration / optimum - 1):+7.3f}% {report.grid_points:5d} "
          f"{report.refinements:7d}", flush=True)


if __name__ == "__main__":
    main()
