"""Plans made for a load: durations of every method and the simulated result, and the cost of the
dynamic limits in TOPP-RA.

    python -m benchmarks.load_planning            # both tables
    python -m benchmarks.load_planning --speed    # only the planner timing
    python -m benchmarks.load_planning --speed --cpu   # its CPU time (a loaded machine)
    python -m benchmarks.load_planning --stronger # only table 3
    python -m benchmarks.load_planning --planned  # only table 1
    python -m benchmarks.load_planning --stronger --load-compensation   # the controller's

Table 1, for `paper-digging` and a shallower cut (0.3 m deep, 2 m long, from x = 3.8 m), soils
none / I / II / III and payloads 0 / 200 / 450 kg: each method's shortest duration with the
dynamic limits on (through `/plan`, in process), then that plan run through `/simulate` with the
load it was planned for (tuned PID, hydraulic plant): valve saturation, a port relief opening, and
the tip's peak error in x and y. An infeasible row names the deepest cut that is feasible.

Table 3, a soil 30 % stronger than planned: every feasible soil row of table 1 planned for its
soil and simulated in a soil of 1.3 x its specific cutting resistance (the controller's
feedforward knows the planned soil only; the PID corrects the rest).

Table 2: the TOPP-RA planner alone (no HTTP) on the presets without a load (the kinematic
planner), with a load but the dynamic limits off (forces reported only), and on (empty bucket;
450 kg): medians of interleaved calls on paths planned before (warm caches); wall time, or
with ``--cpu`` the CPU time of this thread, which a machine loaded by other work inflates less.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from fastapi.testclient import TestClient

from service.app import create_app
from service.settings import Settings

METHODS = ("quintic", "lspb", "toppra", "min_jerk", "jerk_limited")
PATHS = {
    "paper-digging": {"scenario": "paper-digging"},
    "shallower cut 0.3 m": {"path": {"kind": "digging", "start": [3.8, -1.1], "end": [1.8, -1.1],
                                     "depth": 0.3,
                                    "bucket_angle": [-1.9198621771937625, -3.141592653589793]}},
}
SOILS = (None, "I", "II", "III")
SOILS_CUT = ("I", "II", "III")
PAYLOADS = (0, 200, 450)


def _load(soil, payload) -> dict:
    load = {"payload": payload}
    if soil is not None:
        load["soil"] = {"category": soil}
    return load


def table(client, compensation: bool = False) -> None:
    print("| path | soil | payload (kg) | method | T (s) | valve saturated | relief opened "
          "| tip peak error x / y (mm) | <= 10 mm |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for label, path in PATHS.items():
        for soil in SOILS:
            for payload in PAYLOADS:
                for method in METHODS:
                    request = {**path, "method": method, "load": _load(soil, payload)}
                    answer = client.post("/plan", json=request)
                    row = f"| {label} | {soil or 'none'} | {payload} | {method} |"
                    if answer.status_code != 200:
                        error = answer.json()["error"]
                        if error["field"] != "load":
                            print(f"{row} {error['code']}: {error['message'][:60]} | | | | |")
                            continue
                        # no speed helps: the same answer for every method (a test checks it)
                        deepest = next((d["value"] for d in error["details"]
                                        if d["field"] == "path.depth"), None)
                        print(f"| {label} | {soil or 'none'} | {payload} | all | infeasible: "
                              f"{error['value']:.0f} N needed, {error['limit']:.0f} N available"
                              + (f"; deepest cut {deepest:.3f} m" if deepest is not None
                                 else "") + " | | | | |")
                        break
                    duration = answer.json()["summary"]["duration"]
                    simulated = {"plan": request, "payload": payload,
                                 "controller": {"kind": "pid",
                                                "load_compensation": compensation}}
                    if soil is not None:
                        simulated["soil"] = {"category": soil}
                    run = client.post("/simulate", json=simulated)
                    run.raise_for_status()
                    s = run.json()["summary"]
                    saturated = any(c["valve_saturated"] for c in s["cylinders"].values())
                    relief = any(c["relief_opened"] for c in s["cylinders"].values())
                    x, y = s["tip_max_abs_error_x"] * 1e3, s["tip_max_abs_error_y"] * 1e3
                    ok = "yes" if max(x, y) <= 10 and not saturated and not relief else "no"
                    print(f"{row} {duration:.3f} | {'yes' if saturated else 'no'} | "
                          f"{'yes' if relief else 'no'} | {x:.1f} / {y:.1f} | {ok} |")


def stronger_soil_table(client, factor: float = 1.3, compensation: bool = False) -> None:
    from planning.simulation.soil import SOILS

    controller = {"kind": "pid", "load_compensation": compensation}
    print(f"| path | planned soil | payload (kg) | method | T (s) | valve saturated "
          f"| relief opened | tip peak error x / y (mm), soil x {factor:g}"
          f"{', load compensation' if compensation else ''} | <= 30 mm |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for label, path in PATHS.items():
        for soil in SOILS_CUT:
            stronger = {"specific_cutting_resistance":
                        factor * SOILS[soil].specific_cutting_resistance_pa}
            for payload in PAYLOADS:
                for method in METHODS:
                    request = {**path, "method": method, "load": _load(soil, payload)}
                    answer = client.post("/plan", json=request)
                    if answer.status_code != 200:
                        break                       # infeasible for every method: table 1
                    duration = answer.json()["summary"]["duration"]
                    run = client.post("/simulate", json={"plan": request, "payload": payload,
                                                         "soil": stronger,
                                                         "controller": controller})
                    run.raise_for_status()
                    s = run.json()["summary"]
                    saturated = any(c["valve_saturated"] for c in s["cylinders"].values())
                    relief = any(c["relief_opened"] for c in s["cylinders"].values())
                    x, y = s["tip_max_abs_error_x"] * 1e3, s["tip_max_abs_error_y"] * 1e3
                    print(f"| {label} | {soil} | {payload} | {method} | {duration:.3f} | "
                          f"{'yes' if saturated else 'no'} | {'yes' if relief else 'no'} | "
                          f"{x:.1f} / {y:.1f} | {'yes' if max(x, y) <= 30 else 'no'} |")


def speed(calls: int, clock=time.perf_counter) -> None:
    from planning.dynamics.load import Load
    from planning.machine.catalog import MachineCatalog
    from planning.planners import plan
    from planning.planners.problem import PlanProblem, RodLimits
    from application.convert import path_of
    from application.scenarios import scenario_request
    from application.schemas.plan import PlanRequest

    machine = MachineCatalog().get("boreks2201")
    print("| scenario | TOPP-RA | T (s) | planner alone p50 (ms) | ratio to no load | "
          "ratio to dynamics off |")
    print("| --- | --- | --- | --- | --- | --- |")
    for scenario in ("paper-digging", "paper-levelling"):
        request = PlanRequest.model_validate(scenario_request(scenario))
        path = path_of(request.path, machine)
        cases = {"no load (kinematic, no forces)": PlanProblem(machine, path,
                                                               RodLimits.of(machine)),
                 "dynamics off": PlanProblem(machine, path, RodLimits.of(machine), load=Load(),
                                             dynamic_limits=False),
                 "dynamics on, empty bucket": PlanProblem(machine, path, RodLimits.of(machine),
                                                          load=Load()),
                 "dynamics on, 450 kg": PlanProblem(machine, path, RodLimits.of(machine),
                                                    load=Load(450.0))}
        times = {name: [] for name in cases}
        durations = {name: plan(problem, "toppra").duration for name, problem in cases.items()}
        for _ in range(calls):          # interleaved, so a busy machine slows every case alike
            for name, problem in cases.items():
                started = clock()
                plan(problem, "toppra")
                times[name].append(clock() - started)
        base = statistics.median(times["no load (kinematic, no forces)"])
        off = statistics.median(times["dynamics off"])
        for name in cases:
            median = statistics.median(times[name])
            print(f"| {scenario} | {name} | {durations[name]:.3f} | {median * 1e3:.2f} | "
                  f"{median / base:.2f} | {median / off:.2f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speed", action="store_true", help="only the planner timing")
    parser.add_argument("--stronger", action="store_true", help="only table 3")
    parser.add_argument("--planned", action="store_true", help="only table 1")
    parser.add_argument("--calls", type=int, default=40, help="timed calls per case")
    parser.add_argument("--cpu", action="store_true",
                        help="the planner's CPU time in this thread instead of wall time")
    parser.add_argument("--load-compensation", action="store_true",
                        help="simulate with the controller's load compensation on")
    args = parser.parse_args()
    if not (args.stronger or args.planned):
        speed(args.calls, time.thread_time if args.cpu else time.perf_counter)
    if not args.speed:
        client = TestClient(create_app(Settings.from_environment().model_copy(
            update={"log_level": "warning"})))
        with client:
            if not args.stronger:
                table(client, args.load_compensation)
            if not args.planned:
                stronger_soil_table(client, compensation=args.load_compensation)


if __name__ == "__main__":
    main()
