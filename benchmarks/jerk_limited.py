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
   feedforward alone; then the tuned PID on plants the controller's model does not know
   (masses 20 % over, leaks three times the machine file's); each also for the start pose held
   at rest as long (the errors' floor without any motion); then the goal's ratios.
3. Replans on a real uvicorn: ``benchmarks.replan``'s table (a levelling plan's state at
   ``--replans`` samples sent as the start of a new line, request to answer per method, and
   where the time goes).
4. With ``--gap`` only: where the jerk-limited plan's extra time over TOPP-RA comes from, on our
   two paths: the same NLP at 32 and 128 intervals (discretisation) with the machine file's jerk
   limits times 1, 2, 4, 16 and 100 (the jerk limit itself); the Cartesian spline at the machine
   file's limits at 32 to 256 intervals, the rows at 99.5 % and 99.95 % of the limits (what
   the solver's discretisation and margin leave); then the plans from TOPP-RA's law
   as the initial guess instead of the quintic (a local optimum?), and two lower bounds: the
   phase-plane least time (``tests/oracles.py``) without and with the third-order velocity
   limit (the jerk rows' own speed limit).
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
from planning.simulation.hydraulics import HydraulicParameters
from planning.trajectory import JointTrajectory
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
# Then the tuned PID on plants the controller's model does not know: masses 20 % over the
# nominal, and leaks three times the machine file's (a worn valve and seals), where the plan's
# acceleration steps reach a plant the feedforward no longer inverts exactly.
CONTROLLERS = (("tuned", {}), ("paper_table1", {}), ("none", {}),
               ("tuned, masses +20 %", {"model_error": 1.2}),
               ("tuned, leaks x3", "leaks x3"))


def simulation_table(settings, machine, durations: dict) -> None:
    print("\n| path | plan (same duration) | T (s) | controller | rod peak error boom / stick / "
          "bucket (mm) | tip peak error x / y (mm) | tip peaks at t, x / y (s) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    errors = {}
    for name, body in PATHS.items():
        duration = durations[name]
        plans = [(label, method, plan(_problem(body, settings, machine, method=method,
                                                duration=duration), method).joints)
                 for label, method in (("TOPP-RA stretched", "toppra"),
                                       ("jerk-limited", "jerk_limited"))]
        plans.append(("standing still", "still", _standing_still(plans[0][2])))
        for label, method, joints in plans:
            for controller, plant in CONTROLLERS:
                run = simulate(machine, joints, controller=controller.split(",")[0],
                               **_plant_keywords(machine, plant))
                s = run.summary
                errors[name, controller, method] = np.concatenate(
                    [s.max_abs_error, [s.tip_max_abs_error_x, s.tip_max_abs_error_y]])
                rods = " / ".join(f"{e * 1e3:.4f}" for e in s.max_abs_error)
                # when the peaks happen: at the ends (the plan's start and stop) or in between
                at = " / ".join(f"{run.t[np.argmax(np.abs(e))]:.2f}"
                                for e in (run.tip.error_x, run.tip.error_y))
                print(f"| {name} | {label} | {joints.duration:.3f} | {controller} | {rods} | "
                      f"{s.tip_max_abs_error_x * 1e3:.4f} / {s.tip_max_abs_error_y * 1e3:.4f} | "
                      f"{at} |")
    # the goal: the jerk-limited plan's peak errors at most half the stretched TOPP-RA plan's
    # (and how much of TOPP-RA's is there standing still: the floor the plans' shapes sit on)
    print("\n| path | controller | jerk-limited / TOPP-RA peak error, rods boom / stick / bucket "
          "| tip x / y | at most 0.5 | standing still / TOPP-RA, tip x / y |")
    print("| --- | --- | --- | --- | --- | --- |")
    for name in PATHS:
        for controller, _plant in CONTROLLERS:
            ratio = errors[name, controller, "jerk_limited"] / errors[name, controller, "toppra"]
            floor = errors[name, controller, "still"] / errors[name, controller, "toppra"]
            print(f"| {name} | {controller} | {' / '.join(f'{r:.2f}' for r in ratio[:3])} | "
                  f"{ratio[3]:.2f} / {ratio[4]:.2f} | {'yes' if ratio.max() <= 0.5 else 'no'} | "
                  f"{floor[3]:.2f} / {floor[4]:.2f} |")


def _plant_keywords(machine, plant) -> dict:
    """``simulate``'s keywords for a row's plant (the leaks scaled from the machine file's)."""
    if plant != "leaks x3":
        return plant
    params = HydraulicParameters.from_machine(machine)
    return {"hydraulics": {"valve_leakage_m3pspa": 3.0 * params.valve_leakage_m3pspa,
                           "cylinder_leakage_m3pspa": 3.0 * params.cylinder_leakage_m3pspa}}


def _standing_still(joints: JointTrajectory) -> JointTrajectory:
    """The start pose of ``joints`` held at rest at its sample times: what the simulation's
    errors are without any motion."""
    n = joints.t.size
    rest = np.zeros((n, 3))
    return JointTrajectory(joints.t, np.repeat(joints.q[:1], n, axis=0), rest, rest, rest)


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
    # what the solver's discretisation and margin leave, at the machine file's jerk limit: the
    # Cartesian spline at 32 (the planner's) to 256 intervals, the rows at 99.5 % (the planner's
    # from rest, then stretched exactly onto the binding limit) and at 99.95 % of the limits
    import planning.planners.jerk_limited as planner

    name = "cartesian spline, 3 waypoints"
    problem = _problem(PATHS[name], settings, machine, method="jerk_limited")
    toppra = plan(problem, "toppra").duration
    print("\n| path | TOPP-RA T (s) | 15 % over it (s) | intervals | jerk-limited T, rows at "
          "99.5 % (s) | rows at 99.95 % (s) |")
    print("| --- | --- | --- | --- | --- | --- |")
    for intervals in (32, 64, 128, 256):
        cells = []
        for margin in (planner.MARGIN, 5e-4):
            defaults = (intervals, *nlp.solve.__defaults__[1:])
            with (mock.patch.object(nlp.solve, "__defaults__", defaults),
                  mock.patch.object(planner, "MARGIN", margin)):
                duration = plan(dataclasses.replace(problem, budget_s=600.0),
                                "jerk_limited").duration
            cells.append(f"{duration:.6f} (+{duration / toppra - 1:.2%})")
        print(f"| {name} | {toppra:.4f} | {1.15 * toppra:.4f} | {intervals} | "
              f"{' | '.join(cells)} |", flush=True)
    # a local optimum? The same plans from TOPP-RA's time-optimal law as the initial guess
    # (its s, s', s'' at the knots, stretched to 1, 1.2 and 1.5 times its duration; the jerk on
    # each interval from its s'' steps) instead of the quintic's
    print("\n| path | jerk-limited T (s), from the quintic guess | from TOPP-RA's law x1 / "
          "x1.2 / x1.5 (s) | phase plane (s) | phase plane under the third-order velocity "
          "limit (s) |")
    print("| --- | --- | --- | --- | --- |")
    for name in ("joint, 2 waypoints", "cartesian spline, 3 waypoints"):
        problem = _problem(PATHS[name], settings, machine, method="jerk_limited")
        cells = []
        for stretch in (1.0, 1.2, 1.5):
            with mock.patch.object(nlp, "guess_law", _toppra_guess(problem, stretch)):
                cells.append(f"{plan(problem, 'jerk_limited').duration:.6f}")
        plain, capped = _third_order_bound(problem)
        print(f"| {name} | {plan(problem, 'jerk_limited').duration:.6f} | "
              f"{' / '.join(cells)} | {plain:.4f} | {capped:.4f} |", flush=True)


def _third_order_bound(problem, points: int = 401) -> tuple[float, float]:
    """(the phase-plane least time under the rod speed and acceleration limits, the same under
    the third-order velocity limit too) along the problem's one segment (s): the largest s' at
    each of ``points`` values of s from which some s'' and s^(3) keep every rod's acceleration
    and jerk rows (a 2-variable LP, bisected in s') caps x = s'^2 of ``oracles
    .time_optimal_duration`` on 4,001 points. Both bound any jerk-limited plan from below,
    the second more tightly where the jerk rows alone slow the path."""
    from scipy.optimize import linprog

    from planning.optimisation.jerk_limited import rod_path_derivatives
    from planning.planners.time_optimal import checked_paths

    limits = problem.limits
    (path, _tip), = checked_paths(problem)
    s = np.linspace(0.0, 1.0, 4001)
    _length, c1, c2, c3 = rod_path_derivatives(problem.machine, path, s)
    a, j = limits.max_acceleration, limits.max_jerk
    speeds = (limits.max_extend_speed, limits.max_retract_speed)
    plain, _x, curve = oracles.time_optimal_duration(s, c1, c2, a, *speeds, profile=True)

    def feasible(i, v):          # rows in (s'', s^(3)) at (s_i, s' = v)
        rows = np.concatenate([np.stack([c1[i], np.zeros(3)], axis=1),
                               np.stack([3.0 * c2[i] * v, c1[i]], axis=1)])
        room = np.concatenate([a - c2[i] * v * v, j - c3[i] * v**3])
        low = np.concatenate([-a - c2[i] * v * v, -j - c3[i] * v**3])
        return linprog([0.0, 0.0], A_ub=np.vstack([rows, -rows]), b_ub=np.concatenate(
            [room, -low]), bounds=[(None, None)] * 2, method="highs").status == 0

    where = np.linspace(0, s.size - 1, points).astype(int)
    caps = []
    for i in where:
        low, high = 0.0, float(np.sqrt(min(curve[i], 1e4)))
        if not feasible(i, high):
            for _ in range(40):
                middle = (low + high) / 2.0
                low, high = (middle, high) if feasible(i, middle) else (low, middle)
            high = low
        caps.append(high)
    capped = oracles.time_optimal_duration(s, c1, c2, a, *speeds,
                                           velocity_cap=np.interp(s, s[where], caps) ** 2)
    return plain, capped


def _toppra_guess(problem, stretch: float):
    """A stand-in for ``optimisation.jerk_limited.guess_law`` from rest: TOPP-RA's law along the
    problem's one segment lasting ``stretch`` times its duration, at the layout's knots."""
    from planning.planners.time_optimal import checked_paths, kinematic_law

    (path, _tip), = checked_paths(problem)
    law = kinematic_law(problem, path)

    def guess_law(_duration, _boundary, layout):
        duration = law.duration * stretch
        n = layout.intervals
        s, s1, s2, _ = law.unit(np.linspace(0.0, 1.0, n + 1))
        states = np.stack([s, s1 / duration, s2 / duration**2], axis=1)
        states[0], states[-1] = (0.0, 0.0, 0.0), (1.0, 0.0, 0.0)
        jerks = np.diff(states[:, 2]) / (duration / n)
        return np.concatenate([states.ravel(), jerks, [duration]])

    return guess_law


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
