"""TOPP-RA against the tests' independent phase-plane optimum, per path kind and limits.

    python -m benchmarks.toppra_optimality
    python -m benchmarks.toppra_optimality --sweep 60     # random paths and limits instead

One row per case of ``tests/planning/test_time_optimal_oracle.py``: our TOPP-RA duration, the
phase-plane integration's on 20,001 points (``tests/oracles.time_optimal_duration``, from the
oracles' own geometry), how much longer ours is, and toppra's final grid and refinement rounds;
then its random joint walks (``WALKS``: 12-100 waypoints, the phase plane on 40,001-100,001
points), random tip walks (``TIP_WALKS``: Cartesian splines through 12-30 waypoints) and the
cylinder-length waypoints (``CYLINDER_WAYPOINTS``, through the API's ``cylinders`` path).
``--sweep N``: N random paths in turn a tip walk (6-29 waypoints, twice), a joint walk and
cylinder-like joint waypoints (5-24), a line and a parabola, each with random limits (none, by
direction, pump flow with tighter accelerations, or tighter accelerations), and the worst.
"""

from __future__ import annotations

import argparse

import numpy as np

from application.convert import plan_problem
from application.schemas.plan import PlanRequest
from application.settings import ApplicationSettings
from planning.errors import PlanningError
from planning.machine.catalog import MachineCatalog
from planning.paths.tip_paths import LinePath, ParabolaPath, SplinePath
from planning.planners import plan
from planning.planners.problem import CartesianPath, JointPath, PlanProblem, RodLimits
from tests.planning.test_time_optimal_oracle import (CYLINDER_WAYPOINTS, LIMITS, TIP_WALKS,
                                                     WALKS, joint_angles_by_bisection,
                                                     oracle_duration, paths, random_walk,
                                                     tip_walk_path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sweep", type=int, default=0, help="random paths instead")
    arguments = parser.parse_args()
    machine = MachineCatalog().get("boreks2201")
    if arguments.sweep:
        return sweep(machine, arguments.sweep)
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


def _random_limits(rng) -> dict:
    return [{}, {"max_extend_speed": list(rng.uniform(0.05, 0.4, 3)),
                 "max_retract_speed": list(rng.uniform(0.05, 0.4, 3))},
            {"max_pump_flow": float(rng.uniform(0.8e-3, 2e-3)),
             "max_acceleration": list(rng.uniform(0.3, 1.0, 3))},
            {"max_acceleration": list(rng.uniform(0.2, 1.0, 3))}][rng.integers(4)]


def _random_path(machine, rng, kind):
    """(waypoints, path) of a random path of ``kind``."""
    if kind == "tip walk":
        count = int(rng.integers(6, 30))
        points = [np.array([rng.uniform(2.4, 3.4), rng.uniform(-1.4, -0.6),
                            rng.uniform(-2.7, -2.1)])]
        while len(points) < count:
            points.append(points[-1] + rng.uniform(-0.15, 0.15, 3))
        return len(points), CartesianPath((SplinePath(np.array(points),
                                                      machine.segment_lengths[2]),))
    if kind == "joint walk":
        count = int(rng.integers(5, 25))
        return count, JointPath(random_walk(machine, count, int(rng.integers(10**6))))
    start, end = (rng.uniform(3.0, 4.0), rng.uniform(-1.3, -0.9)), \
        (rng.uniform(1.8, 2.6), rng.uniform(-1.3, -0.9))
    if kind == "line":
        return 2, CartesianPath((LinePath(start, end, tuple(rng.uniform(-2.8, -2.0, 2))),))
    return 2, CartesianPath((ParabolaPath(start, end, rng.uniform(0.1, 0.5), (
        rng.uniform(-2.0, -1.8), rng.uniform(-3.1, -2.6))),))


def sweep(machine, count: int, seed: int = 1) -> None:
    """``count`` random paths and limits against the phase plane, and the worst."""
    rng = np.random.default_rng(seed)
    kinds = ("tip walk", "tip walk", "joint walk", "joint walk", "line", "parabola")
    worst = 0.0
    for trial in range(count):
        kind = kinds[trial % len(kinds)]
        limits_given = _random_limits(rng)
        waypoints, path = _random_path(machine, rng, kind)
        limits = RodLimits.of(machine, **limits_given)
        try:
            result = plan(PlanProblem(machine, path, limits), "toppra")
        except PlanningError as error:
            print(f"{kind:13s} {waypoints:3d} waypoints: refused ({type(error).__name__})")
            continue
        optimum = oracle_duration(machine, path, limits, 20001 * max(2, waypoints // 5))
        worst = max(worst, result.duration / optimum - 1)
        _row(kind, f"{waypoints} wp, {'/'.join(sorted(limits_given)) or 'machine'}"[:17],
             result, optimum)
    print(f"worst: {100 * worst:+.3f} %")


def _row(case, kind, result, optimum) -> None:
    report = result.diagnostics.toppra[0]
    print(f"{case:13s} {kind:17s} {result.duration:11.4f} {optimum:11.4f} "
          f"{100 * (result.duration / optimum - 1):+7.3f}% {report.grid_points:5d} "
          f"{report.refinements:7d}", flush=True)


if __name__ == "__main__":
    main()
