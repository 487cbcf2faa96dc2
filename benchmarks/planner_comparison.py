"""Every method on the paper's presets, side by side with toppra, Ruckig and jtraj.

    python -m benchmarks.planner_comparison [--calls 30] [--toppra-only] [--cpu]

Table 1, per preset and method: `/plan` latency through the ASGI app (median of N calls, in
process) and the planned (shortest) duration.
Table 2, the same run: our toppra planner against raw toppra (the same path object, constraint and
grid: only `TOPPRA(...).compute_parameterization`), Ruckig's time-optimal rest-to-rest move
between the same end poses with constant joint limits made safe for the rod limits over the whole
joint range, and roboticstoolbox-python's `jtraj` against our quintic for a joint move with the
same samples. Ruckig and roboticstoolbox are optional: rows say when they are missing. Ours on a
repeated path, ours on a new path and raw toppra are timed interleaved (``--toppra-only``: those
rows alone; ``--cpu``: their CPU time in this thread instead of wall time, for a machine loaded
by other processes, whose share of the cores the wall times would measure too).
"""

from __future__ import annotations

import dataclasses
import argparse
import os
import time

import numpy as np
from fastapi.testclient import TestClient

from application.convert import plan_problem
from application.schemas.plan import PlanRequest
from planning.kinematics.cylinders import cylinder_derivatives
from planning.machine.catalog import MachineCatalog
from planning.planners import PLANNERS, plan
from planning.planners.problem import JointPath, PlanProblem, RodLimits
from planning.planners.time_optimal import (_Coefficients, held_problem, initial_grid,
                                            toppra_rows)
from planning.planners.toppra_library import toppra_solver
from service.app import create_app
from service.settings import Settings
from benchmarks.timing import interleaved_ms, median_ms


def safe_joint_limits(machine, limits):
    """Constant joint velocity and acceleration limits that keep every rod within its limits
    anywhere in the joint range (the conservative stand-in the planners avoid)."""
    grid = np.linspace(machine.joint_limits[:, 0], machine.joint_limits[:, 1], 4001)
    _, first, second = cylinder_derivatives(machine, grid)
    velocity = limits.max_speed / np.abs(first).max(axis=0)
    acceleration = (limits.max_acceleration - np.abs(second).max(axis=0) * velocity**2) \
        / np.abs(first).max(axis=0)
    return velocity, acceleration


def ruckig_duration(q0, q1, velocity, acceleration) -> float:
    from ruckig import InputParameter, Result, Ruckig, Trajectory

    otg, given, trajectory = Ruckig(3), InputParameter(3), Trajectory(3)
    given.current_position, given.target_position = list(q0), list(q1)
    given.current_velocity = given.current_acceleration = [0.0] * 3
    given.target_velocity = given.target_acceleration = [0.0] * 3
    given.max_velocity, given.max_acceleration = list(velocity), list(acceleration)
    given.max_jerk = [1e4] * 3          # effectively no jerk limit: the limits above bind
    if otg.calculate(given, trajectory) not in (Result.Working, Result.Finished):
        return float("nan")
    return trajectory.duration


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--calls", type=int, default=30)
    parser.add_argument("--toppra-only", action="store_true",
                        help="only the TOPP-RA rows of table 2 (ours against raw toppra)")
    parser.add_argument("--cpu", action="store_true",
                        help="time table 2's TOPP-RA rows in CPU time of this thread "
                             "(time.thread_time), not wall time")
    args = parser.parse_args()
    app = create_app(Settings.from_environment(log_level="warning"))
    client = TestClient(app)
    machine = MachineCatalog().get("boreks2201")
    scenarios = [entry["name"] for entry in client.get("/scenarios").json()]

    print(f"{'scenario':16s} {'method':9s} {'T (s)':>7s} {'/plan p50 (ms)':>15s}")
    durations = {}
    for name in [] if args.toppra_only else scenarios:
        for method in PLANNERS:
            body = {"scenario": name, "method": method,
                    "limits": {"dynamics": False}}     # the rod limits, as raw toppra below
            response = client.post("/plan", json=body)
            if response.status_code != 200:
                print(f"{name:16s} {method:9s} failed: {response.json()['error']['message']}")
                continue
            durations[name, method] = response.json()["summary"]["duration"]
            latency = median_ms(lambda: client.post("/plan", json=body), args.calls)
            print(f"{name:16s} {method:9s} {durations[name, method]:7.3f} {latency:15.2f}")

    print()
    print(f"load average {os.getloadavg()[0]:.1f}; the TOPP-RA rows in "
          + ("CPU time of this thread" if args.cpu else "wall time"))
    print(f"{'scenario':16s} {'comparison':44s} {'ours':>9s} {'theirs':>9s} {'ratio':>7s}")
    for name in scenarios:
        request = PlanRequest.model_validate(
            {**client.get("/scenarios").json()[scenarios.index(name)]["request"],
             "limits": {"dynamics": False}})
        problem = plan_problem(request, machine, app.state.settings)
        from planning.paths.joint_paths import TipFollowingPath

        path = TipFollowingPath(machine, problem.path.segments[0])
        grid, held = initial_grid(path), held_problem(problem)

        def raw():      # toppra alone with our rows on our first grid (the rows built too)
            rows = toppra_rows(held, path, _Coefficients(machine, path, grid))
            toppra_solver(path, grid, rows).compute_parameterization(0.0, 0.0)

        # A path never planned before (its start moved by a micrometre per call) pays for the
        # path check and the rod coefficients, which a repeated path finds cached.
        fresh = iter(range(1, 10**6))

        def new_path():
            segment = problem.path.segments[0]
            start = (segment.start[0] + 1e-6 * next(fresh), segment.start[1])
            moved = dataclasses.replace(segment, start=start)
            plan(dataclasses.replace(problem, path=dataclasses.replace(
                problem.path, segments=(moved,))), "toppra")

        # interleaved, so that a busy machine slows the three alike
        ours_ms, new_ms, raw_ms = interleaved_ms(
            [lambda: plan(problem, "toppra"), new_path, raw], args.calls,
            time.thread_time if args.cpu else time.perf_counter)
        print(f"{name:16s} {'toppra planner vs raw toppra, ms':44s} {ours_ms:9.2f} "
              f"{raw_ms:9.2f} {ours_ms / raw_ms:7.2f}")
        print(f"{name:16s} {'  the same on a new path each call, ms':44s} {new_ms:9.2f} "
              f"{raw_ms:9.2f} {new_ms / raw_ms:7.2f}")
        if args.toppra_only:
            continue
        fastest = plan(problem, "toppra")
        q0, q1 = fastest.joints.q[0], fastest.joints.q[-1]
        try:
            velocity, acceleration = safe_joint_limits(machine, problem.limits)
            theirs = ruckig_duration(q0, q1, velocity, acceleration)
            print(f"{name:16s} {'duration: toppra vs Ruckig (safe joint limits), s':44s} "
                  f"{fastest.duration:9.3f} {theirs:9.3f} {fastest.duration / theirs:7.2f}")
        except ImportError:
            print(f"{name:16s} Ruckig is not installed")

    if args.toppra_only:
        return
    try:
        from roboticstoolbox import jtraj
    except ImportError:
        print("roboticstoolbox-python is not installed: no jtraj row")
        return
    waypoints = np.array([[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491]])
    problem = PlanProblem(machine, JointPath(waypoints), RodLimits.of(machine), duration=8.0)
    samples = plan(problem, "quintic").joints.t
    ours_ms = median_ms(lambda: plan(problem, "quintic"), args.calls)
    theirs_ms = median_ms(lambda: jtraj(waypoints[0], waypoints[1], samples), args.calls)
    print(f"{'joint move':16s} {'quintic planner vs jtraj, 1,601 samples, ms':44s} "
          f"{ours_ms:9.2f} {theirs_ms:9.2f} {ours_ms / theirs_ms:7.2f}")
    from planning.interpolation.quintic import QuinticSpline

    def polynomials_only():
        spline = QuinticSpline([0.0, 8.0], waypoints, 0, 0, 0, 0)
        return [spline(samples, order) for order in range(3)]

    core_ms = median_ms(polynomials_only, args.calls)
    print(f"{'joint move':16s} {'its joint polynomials alone vs jtraj, ms':44s} "
          f"{core_ms:9.2f} {theirs_ms:9.2f} {core_ms / theirs_ms:7.2f}")


if __name__ == "__main__":
    main()
