"""The jerk-limited method side by side with TOPP-RA, in one run (three tables).

    python -m benchmarks.jerk_limited [--calls 10] [--replans 30] [--no-replans] [--gap]
                                      [--own-replans]

1. Plans: the presets and two paths of ours (a joint move, a Cartesian spline through three tip
   waypoints): TOPP-RA's and the jerk-limited durations at the machine file's limits, the
   jerk-limited plan's peak rod jerk over its limit from third differences of the cylinder
   lengths of its own samples at 0.2 ms (vector geometry, ``tests/oracles.py``), and its warm
   planner and Ipopt times (median of ``--calls``) and the planner's least CPU time over them
   (the process's, which other processes on a loaded machine add less to than to the wall
   time).
2. Simulated, same controller, same duration: the jerk-limited plan and the TOPP-RA plan
   stretched to the jerk-limited duration; peak rod and tip errors (and when the tip's happen)
   under the tuned PID with the valve feedforward, the paper's Table 1 gains with it, and the
   feedforward alone.
3. Replans on a real uvicorn: ``benchmarks.replan``'s table (a levelling plan's state at
   ``--replans`` samples sent as the start of a new line, request to answer per method, and
   where the time goes).
4. With ``--gap`` only: where the jerk-limited plan's extra time over TOPP-RA comes from, on our
   two paths: the same NLP at 32 and 128 intervals (discretisation) with the machine file's jerk
   limits times 1, 2, 4, 16 and 100 (the jerk limit itself).
5. With ``--own-replans`` only: replans from the jerk-limited plan's own states (FINDINGS F17):
   the joint move, a levelling line and a digging parabola planned from rest, then from their
   states at 5 ... 98 % of the way (q', q'', and q''' as ``start_jerk`` or not) onto the rest of
   the same path, in process: each replan's duration against the time the first plan had left,
   its Ipopt iterations, or the refusal.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from application.convert import plan_problem
from application.schemas.plan import PlanRequest
from planning.machine.catalog import MachineCatalog
from planning.planners import plan
from planning.simulation.closed_loop import simulate
from service.settings import Settings
from tests import oracles

from benchmarks.replan import replan_table

PATHS = {
    "paper-digging": {"scenario": "paper-digging"},
    "paper-levelling": {"scenario": "paper-levelling"},
    "joint, 2 waypoints": {"path": {"kind": "joint", "waypoints": [[0.0, -1.5708, -1.0472],
                                                                   [0.3491, -1.0472, -0.3491]]}},
    "cartesian spline, 3 waypoints": {"path": {"kind": "cartesian", "waypoints": [
        [3.2, -1.0, -2.0], [2.5, -1.6, -2.5], [1.6, -1.3, -2.9]]}},
}


def _problem(body: dict, settings, machine, **extra):
    request = PlanRequest.model_validate({**body, **extra})
    return plan_problem(request, machine, settings)


def _jerk_by_differences(machine, result) -> np.ndarray:
    lengths = oracles.cylinder_lengths(machine, result.joints.q)[:-1]
    return np.abs(np.diff(lengths, 3, axis=0)).max(axis=0) / result.joints.t[1] ** 3


def plans_table(settings, machine, calls: int) -> dict:
    print("| path | TOPP-RA T (s) | jerk-limited T (s) | longer by | peak rod jerk / limit, "
          "boom / stick / bucket | warm planner p50 (ms) | warm planner CPU, least (ms) | "
          "Ipopt p50 (ms) | iterations, first call / warm |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    durations = {}
    for name, body in PATHS.items():
        problem = _problem(body, settings, machine, method="jerk_limited")
        toppra = plan(problem, "toppra")
        result = plan(problem, "jerk_limited")
        dense = plan(_problem(body, settings, machine, method="jerk_limited",
                              sample_time=2e-4), "jerk_limited")
        ratio = _jerk_by_differences(machine, dense) / problem.limits.max_jerk
        walls, cpus, solves = [], [], []
        for _ in range(calls):
            started, cpu = time.perf_counter(), time.process_time()
            again = plan(problem, "jerk_limited")
            walls.append(time.perf_counter() - started)
            cpus.append(time.process_time() - cpu)
            solves.append(sum(r.solve_time for r in again.diagnostics.solver))
        iterations = (f"{sum(r.iterations for r in result.diagnostics.solver)} / "
                      f"{sum(r.iterations for r in again.diagnostics.solver)}")
        durations[name] = result.duration
        print(f"| {name} | {toppra.duration:.3f} | {result.duration:.3f} | "
              f"{result.duration / toppra.duration - 1:.1%} | "
              f"{' / '.join(f'{r:.4f}' for r in ratio)} | {statistics.median(walls) * 1e3:.0f} | "
              f"{min(cpus) * 1e3:.0f} | {statistics.median(solves) * 1e3:.0f} | {iterations} |")
    return durations


# The tuned PID with the valve feedforward (what /simulate runs by default), the paper's Table 1
# gains with the same feedforward, and the feedforward alone: with no feedback the error is the
# feedforward's model error, which says whether the plan's acceleration steps are what is left.
CONTROLLERS = ("tuned", "paper_table1", "none")


def simulation_table(settings, machine, durations: dict) -> None:
    print("\n| path | plan (same duration) | T (s) | controller | rod peak error boom / stick / "
          "bucket (mm) | tip peak error x / y (mm) | tip peaks at t, x / y (s) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, body in PATHS.items():
        duration = durations[name]
        for label, method in (("TOPP-RA stretched", "toppra"), ("jerk-limited", "jerk_limited")):
            result = plan(_problem(body, settings, machine, method=method, duration=duration),
                          method)
            for controller in CONTROLLERS:
                run = simulate(machine, result.joints, controller=controller)
                s = run.summary
                rods = " / ".join(f"{e * 1e3:.2f}" for e in s.max_abs_error)
                # when the peaks happen: at the ends (the plan's start and stop) or in between
                at = " / ".join(f"{run.t[np.argmax(np.abs(e))]:.2f}"
                                for e in (run.tip.error_x, run.tip.error_y))
                print(f"| {name} | {label} | {result.duration:.3f} | {controller} | {rods} | "
                      f"{s.tip_max_abs_error_x * 1e3:.2f} / {s.tip_max_abs_error_y * 1e3:.2f} | "
                      f"{at} |")


def gap_table(settings, machine) -> None:
    import dataclasses
    from unittest import mock

    import planning.optimisation.jerk_limited as nlp

    print("| path | TOPP-RA T (s) | jerk limit | jerk-limited T, 32 intervals (s) | "
          "128 intervals (s) |")
    print("| --- | --- | --- | --- | --- |")
    for name in ("joint, 2 waypoints", "cartesian spline, 3 waypoints"):
        problem = _problem(PATHS[name], settings, machine, method="jerk_limited")
        toppra = plan(problem, "toppra").duration
        for factor in (1, 2, 4, 16, 100):
            limits = dataclasses.replace(problem.limits, max_jerk=problem.limits.max_jerk * factor)
            cells = []
            for intervals in (32, 128):
                defaults = (intervals, *nlp.solve.__defaults__[1:])
                with mock.patch.object(nlp.solve, "__defaults__", defaults):
                    duration = plan(dataclasses.replace(problem, limits=limits, budget_s=120.0),
                                    "jerk_limited").duration
                cells.append(f"{duration:.4f} (+{duration / toppra - 1:.1%})")
            print(f"| {name} | {toppra:.4f} | x{factor} | {' | '.join(cells)} |", flush=True)


OWN_FRACTIONS = (0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.65, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95,
                 0.98)


def own_replans_table(machine) -> None:
    from planning.paths.tip_paths import LinePath, ParabolaPath
    from planning.planners.problem import (BoundaryState, CartesianPath, JointPath, PlanProblem,
                                           RodLimits)

    line = np.array(PATHS["joint, 2 waypoints"]["path"]["waypoints"])
    level = LinePath((3.4, -1.1), (1.4, -1.1), (-2.4435, -2.4435))
    dig = ParabolaPath((3.2, -1.1), (1.2, -1.1), 0.5, (-1.9199, -3.1416))

    def rest(kind, first, k):
        """The rest of the first plan's path from its sample k."""
        if kind == "joint move":
            return JointPath(np.array([first.joints.q[k], line[1]]))
        x, y, psi = first.tip[k]
        if kind == "levelling line":
            return CartesianPath((LinePath((x, y), level.end, (psi, psi)),), "cartesian")
        u = (x - dig.start[0]) / (dig.end[0] - dig.start[0])
        return CartesianPath((ParabolaPath((x, y), dig.end, dig.depth * (1 - u) ** 2,
                                           (psi, dig.bucket_angle[1])),), "cartesian")

    limits = RodLimits.of(machine)
    print("| path | at | time left (s) | replan T (s), no start_jerk | longer by | iterations | "
          "replan T (s), start_jerk | longer by | iterations |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for kind, path in (("joint move", JointPath(line)),
                       ("levelling line", CartesianPath((level,), "cartesian")),
                       ("digging parabola", CartesianPath((dig,), "cartesian"))):
        first = plan(PlanProblem(machine, path, limits, sample_time=1e-3), "jerk_limited")
        for fraction in OWN_FRACTIONS:
            k = int(round(fraction * (first.joints.t.size - 1)))
            left = first.duration - first.joints.t[k]
            cells = []
            for jerk in (None, first.joints.qddd[k]):
                state = BoundaryState(first.joints.qd[k], first.joints.qdd[k], np.zeros(3),
                                      np.zeros(3), jerk)
                try:
                    second = plan(PlanProblem(machine, rest(kind, first, k), limits,
                                              sample_time=1e-3, boundary=state, budget_s=60.0),
                                  "jerk_limited")
                except Exception as error:          # the refusal is the figure
                    cells.append(f"{type(error).__name__} ({getattr(error, 'field', '')}) | | ")
                    continue
                cells.append(f"{second.duration:.6f} | {second.duration / left - 1:+.3%} | "
                             f"{sum(r.iterations for r in second.diagnostics.solver)}")
            print(f"| {kind} | {fraction:.0%} | {left:.6f} | {' | '.join(cells)} |", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=10)
    parser.add_argument("--replans", type=int, default=30)
    parser.add_argument("--gap", action="store_true", help="only the duration-gap table")
    parser.add_argument("--own-replans", action="store_true",
                        help="only the table of replans from the plan's own states")
    parser.add_argument("--no-replans", action="store_true",
                        help="tables 1 and 2 only (benchmarks.replan prints table 3 alone)")
    arguments = parser.parse_args()
    settings = Settings.from_environment()
    machine = MachineCatalog(settings.models_dir).get(settings.default_machine)
    if arguments.gap:
        gap_table(settings, machine)
        return
    if arguments.own_replans:
        own_replans_table(machine)
        return
    durations = plans_table(settings, machine, arguments.calls)
    simulation_table(settings, machine, durations)
    if not arguments.no_replans:
        replan_table(arguments.replans)


if __name__ == "__main__":
    main()
