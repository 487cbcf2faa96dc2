"""Replans, request to answer on a real uvicorn (issue 15), with where the time goes.

    python -m benchmarks.replan [--replans 10] [--sample-time 0.005] [--methods quintic,lspb]
    python -m benchmarks.replan --cpu [--replans 10] [--methods ...]   # CPU time in process only
    python -m benchmarks.replan --stages [--methods ...]   # where a replan's CPU time goes
    python -m benchmarks.replan --hop      # the worker hand-off's round trip by answer size

A levelling plan's state at ``--replans`` samples (15 % to 85 % of it) is sent as the start of
a new line to x = 0.8 m at the same height and bucket angle, for each method: a new path every
request, as a replan is, one client on one keep-alive connection, the server on loopback (one web
process, its two worker processes), timed once the server's processes are idle (``/readyz``
answers while the spares still warm up and change places with the serving workers). Printed per method (medians over the replans): p50 and p90
request to answer; from the answers' ``Server-Timing``, the time in the worker process
(``work``: validation done, the plan and its bytes) and the rest of the server's time
(``total`` - ``work``: the web process's HTTP, validation and routing, the hop to the worker and
back, and on a loaded machine the niced worker waiting for a CPU), and the client's side
(request to answer - ``total``: loopback, the client's HTTP and JSON); then the same bodies
timed stage by stage in this process, each just before the server's (warm: parse and validate, the planning problem, the
planner, the payload, the answer's bytes). The largest start mismatch in q, q' and q'' against
the state sent says the replan is continuous.
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import statistics
import time

import numpy as np

from application.answers import plan_response, render
from application.convert import plan_payload, plan_problem
from application.schemas.plan import PlanRequest
from planning.machine.catalog import MachineCatalog
from planning.planners import plan as run_planner
from service.settings import Settings
from benchmarks.timing import wait_until_idle

METHODS = ("quintic", "lspb", "toppra", "jerk_limited")
JOINTS = ("boom", "stick", "bucket")


def replan_bodies(first: dict, method: str, replans: int, sample_time: float | None) -> list:
    """(request body, the state sent) for ``replans`` samples of the answer ``first``."""
    n = len(first["t"])
    bodies = []
    for k in np.linspace(0.15 * n, 0.85 * n, replans).astype(int):
        x, y, psi = (first["tip"][key][k] for key in ("x", "y", "bucket_angle"))
        state = {f"start_{rate}": {j: first["joints"][j][rate][k] for j in JOINTS}
                 for rate in ("velocity", "acceleration")}
        if method == "jerk_limited":
            state["start_jerk"] = {j: first["joints"][j]["jerk"][k] for j in JOINTS}
        body = {"method": method, **state, "path": {
            "kind": "levelling", "start": [x, y], "end": [0.8, y], "bucket_angle": psi}}
        if sample_time is not None:
            body["sample_time"] = sample_time
        sent = [[first["joints"][j][rate][k] for j in JOINTS]
                for rate in ("angle", "velocity", "acceleration")]
        bodies.append((json.dumps(body).encode(), sent))
    return bodies


class Client:
    """One keep-alive connection to the server (opened again when the server has closed it:
    uvicorn closes one idle for 5 s, as it is while this process times a slow method's body
    on a loaded machine)."""

    def __init__(self, url: str) -> None:
        host, port = url.removeprefix("http://").split(":")
        self.connection = http.client.HTTPConnection(host, int(port), timeout=60)

    def post(self, data: bytes) -> tuple[int, dict, float, dict]:
        """(status, answer, seconds to the answer's end, the server's ``Server-Timing`` in
        s by name)."""
        for attempt in range(2):
            started = time.perf_counter()
            try:
                self.connection.request("POST", "/plan", data,
                                        {"content-type": "application/json"})
                response = self.connection.getresponse()
                break
            except (http.client.RemoteDisconnected, BrokenPipeError, ConnectionResetError):
                self.connection.close()     # closed while idle: the next attempt reconnects
                if attempt:
                    raise
        content = response.read()
        elapsed = time.perf_counter() - started
        timing = {}
        for part in (response.getheader("server-timing") or "").split(","):
            name, _, duration = part.strip().partition(";dur=")
            if duration:
                timing[name] = float(duration) / 1e3
        return response.status, json.loads(content), elapsed, timing


STAGES = ("validate", "problem", "planner", "payload", "answer bytes")


def stage_times(data: bytes, catalog: MachineCatalog, settings: Settings) -> dict[str, float]:
    """Seconds of each stage of one /plan answer, in this process."""
    times, started = {}, time.perf_counter()
    request = PlanRequest.model_validate_json(data)
    times["validate"], started = time.perf_counter() - started, time.perf_counter()
    machine = catalog.get(request.machine or settings.default_machine)
    problem = plan_problem(request, machine, settings)
    times["problem"], started = time.perf_counter() - started, time.perf_counter()
    result = run_planner(problem, request.method)
    times["planner"], started = time.perf_counter() - started, time.perf_counter()
    payload = plan_payload(machine, result, request)
    times["payload"], started = time.perf_counter() - started, time.perf_counter()
    render(payload, "plan", request.format, "json")
    times["answer bytes"] = time.perf_counter() - started
    return times


def replan_table(replans: int, sample_time: float | None = None,
                 methods: tuple = METHODS) -> None:
    """Print the replan table (see the module's docstring)."""
    from tests.live_server import live_server

    settings = Settings.from_environment()
    catalog = MachineCatalog(settings.models_dir)
    print(f"sample_time {sample_time if sample_time is not None else 'default (0.005)'} s, "
          f"load average {os.getloadavg()[0]:.1f} at the start")
    with live_server("/readyz", env={"BACKHOE_LOG_LEVEL": "warning"}, timeout_s=300) as url:
        # /readyz answers while the spares still warm up and change places: timings taken
        # then measured that competition (the quintic, first in the table, at 4x its planner)
        print(f"server idle {wait_until_idle():.1f} s after /readyz", flush=True)
        print("\n| method | replans | answered | p50 request to answer (ms) | p90 (ms) | "
              "in the worker (ms) | web process and hop (ms) | client and loopback (ms) | "
              + " | ".join(f"in process: {stage} (ms)" for stage in STAGES)
              + " | in process, all (ms) | answer (kB) | largest start mismatch q / q' / q'' |")
        print("| --- " * (10 + len(STAGES)) + "|")
        client = Client(url)
        for method in methods:
            status, first, _, _ = client.post(json.dumps(
                {"scenario": "paper-levelling", "method": method}).encode())
            if status != 200:
                print(f"| {method} | - | preset refused: {first['error']['message'][:60]} |")
                continue
            bodies = replan_bodies(first, method, replans, sample_time)
            client.post(bodies[0][0])           # this method's first use in the worker
            stage_times(bodies[0][0], catalog, settings)    # warm, as the worker is
            walls, answered, mismatch, refusal, size = [], 0, np.zeros(3), "", 0
            work, server, stages = [], [], []
            for data, sent in bodies:   # the server and this process in turn: loaded alike
                stages.append(stage_times(data, catalog, settings))
                status, answer, wall, timing = client.post(data)
                walls.append(wall)
                work.append(timing.get("work", np.nan))
                server.append(timing.get("total", np.nan))
                if status != 200:
                    refusal = f"{status}: {answer['error']['message'][:70]}"
                    continue
                answered += 1
                size = max(size, len(json.dumps(answer)))
                for i, rate in enumerate(("angle", "velocity", "acceleration")):
                    got = [answer["joints"][j][rate][0] for j in JOINTS]
                    mismatch[i] = max(mismatch[i], float(np.max(np.abs(np.subtract(got,
                                                                                   sent[i])))))
            medians = {stage: statistics.median(s[stage] for s in stages) for stage in STAGES}
            in_process = statistics.median(sum(s.values()) for s in stages)
            p50 = statistics.median(walls)
            p90 = sorted(walls)[min(len(walls) - 1, int(0.9 * len(walls)))]
            shown = " / ".join(f"{m:.1e}" for m in mismatch) if answered else refusal
            in_worker = statistics.median(work)
            web = statistics.median(np.subtract(server, work))
            client_side = statistics.median(np.subtract(walls, server))
            print(f"| {method} | {len(bodies)} | {answered} | {p50 * 1e3:.1f} | {p90 * 1e3:.1f} | "
                  f"{in_worker * 1e3:.1f} | {web * 1e3:.1f} | {client_side * 1e3:.1f} | "
                  + " | ".join(f"{medians[stage] * 1e3:.2f}" for stage in STAGES)
                  + f" | {in_process * 1e3:.1f} | {size / 1e3:.0f} | {shown} |", flush=True)
    print(f"load average {os.getloadavg()[0]:.1f} at the end")


def cpu_table(replans: int, sample_time: float | None = None, methods: tuple = METHODS,
              runs: int = 5) -> None:
    """Print each method's replan CPU time in this process, no server: the same bodies, each
    timed ``runs`` times (``time.thread_time``, which other processes on the cores do not add
    to), its fastest kept, the median over the bodies. For comparing trees on a loaded machine,
    where wall times say little. Every run plans its path afresh (the prepared paths are
    forgotten first), as the server does a replan's new path."""
    from planning.paths.joint_paths import PREPARED_TIP_PATHS

    settings = Settings.from_environment()
    catalog = MachineCatalog(settings.models_dir)
    print(f"load average {os.getloadavg()[0]:.1f} at the start\n")
    print(f"| method | replans | CPU per replan, fastest of {runs}, median (ms) |")
    print("| --- | --- | --- |")
    for method in methods:
        first = json.loads(plan_response(catalog, settings, PlanRequest.model_validate(
            {"scenario": "paper-levelling", "method": method}), "json"))
        bodies = replan_bodies(first, method, replans, sample_time)
        stage_times(bodies[0][0], catalog, settings)        # warm
        fastest = []
        for data, _ in bodies:
            times = []
            for _ in range(runs):
                PREPARED_TIP_PATHS.clear()
                started = time.thread_time()
                stage_times(data, catalog, settings)
                times.append(time.thread_time() - started)
            fastest.append(min(times))
        print(f"| {method} | {len(bodies)} | {statistics.median(fastest) * 1e3:.1f} |",
              flush=True)
    print(f"\nload average {os.getloadavg()[0]:.1f} at the end")


STAGES_OF = {
    "quintic": ("planning.planners.quintic:_shortest_on_path", "the duration search"),
    "lspb": ("planning.planners.lspb:moving_trapezoid", "the duration search"),
    "toppra": ("planning.planners.time_optimal:_solve", "the solve (rows, passes, checks)"),
    "jerk_limited": ("planning.planners.jerk_limited:plan", "the plan"),
}
"""Each method's own part of a replan, timed by ``stages_table``."""
COMMON_STAGES = (
    ("application.convert:plan_problem", "the planning problem"),
    ("planning.paths.joint_paths:checked_tip_following_path", "the path's check (IK along it)"),
    ("planning.constraints:_path_forces", "the path's force terms (jets, dynamics, spline)"),
    ("planning.planners.path_following:unit_peaks", "exact rod peaks (quintic, LSPB)"),
    ("planning.planners.time_optimal:_exact_peaks", "exact rod peaks (TOPP-RA)"),
    ("planning.planners.load_limits:dense_load_check", "dense dynamic check (TOPP-RA)"),
    ("planning.planners.path_following:plan_segments", "samples, forces, force peaks"),
    ("planning.constraints:ForcePeaks.of_motion", "  of which the exact force peaks"),
    ("planning.planners.load_limits:segment_force_peaks", "  of which the dense force peaks"),
    ("application.convert:plan_payload", "the payload"),
    ("application.answers:render", "the answer's bytes (orjson)"),
)
"""(module:function, what it is) timed in every replan by ``stages_table``."""


class _Timed:
    """Functions replaced, for the table, by wrappers adding their CPU time (``thread_time``,
    outermost calls only) to ``seconds``; put back by ``restore``."""

    def __init__(self, targets) -> None:
        import importlib
        import sys

        self.seconds, self._undo = {}, []
        for target in targets:
            module_name, name = target.split(":")
            owner = importlib.import_module(module_name)
            *path, leaf = name.split(".")
            for part in path:
                owner = getattr(owner, part)
            original = getattr(owner, leaf)
            wrapper = self._wrapper(target, original)
            self.seconds[target] = 0.0
            # the owner's attribute, and every module that imported the function by name
            places = [owner] + ([m for m in list(sys.modules.values())
                                 if getattr(m, leaf, None) is original] if not path else [])
            for place in places:
                self._undo.append((place, leaf, place.__dict__.get(leaf, original)))
                setattr(place, leaf, wrapper)

    def _wrapper(self, target, original):
        depth = [0]

        def timed(*args, **kwargs):
            depth[0] += 1
            started = time.thread_time()
            try:
                return original(*args, **kwargs)
            finally:
                depth[0] -= 1
                if not depth[0]:
                    self.seconds[target] += time.thread_time() - started
        return timed

    def restore(self) -> None:
        for place, leaf, value in reversed(self._undo):
            setattr(place, leaf, value)


def stages_table(replans: int, sample_time: float | None = None, methods: tuple = METHODS,
                 runs: int = 5) -> None:
    """Print where a replan's CPU time goes in this process (no server): the bodies of
    ``replan_table``, each planned ``runs`` times afresh (its prepared path forgotten first),
    the CPU time (``time.thread_time``) of each stage per replan, the mean over them. Stages
    overlap where one calls another: the path's force terms and the exact rod peaks are made
    inside the method's own part, the force peaks inside "samples, forces, force peaks"."""
    from planning.paths.joint_paths import PREPARED_TIP_PATHS

    settings = Settings.from_environment()
    catalog = MachineCatalog(settings.models_dir)
    print(f"load average {os.getloadavg()[0]:.1f} at the start\n")
    columns = {}
    for method in methods:
        first = json.loads(plan_response(catalog, settings, PlanRequest.model_validate(
            {"scenario": "paper-levelling", "method": method}), "json"))
        bodies = replan_bodies(first, method, replans, sample_time)
        stage_times(bodies[0][0], catalog, settings)        # warm
        own = STAGES_OF.get(method)
        timed = _Timed([target for target, _ in COMMON_STAGES] + ([own[0]] if own else []))
        try:
            total = 0.0
            for _ in range(runs):
                for data, _ in bodies:
                    PREPARED_TIP_PATHS.clear()
                    started = time.thread_time()
                    stage_times(data, catalog, settings)
                    total += time.thread_time() - started
        finally:
            timed.restore()
        count = runs * len(bodies)
        columns[method] = {"all": total / count,
                           **{key: value / count for key, value in timed.seconds.items()}}
    print("| stage (CPU per replan, ms) | " + " | ".join(methods) + " |")
    print("| --- " * (len(methods) + 1) + "|")
    rows = [("all", "the whole replan in process (validation to bytes)"),
            ("own", "the method's own part (see below)")] + list(COMMON_STAGES)
    for key, label in rows:
        cells = []
        for method in methods:
            target = STAGES_OF[method][0] if key == "own" and method in STAGES_OF else key
            value = columns[method].get(target)
            cells.append("-" if not value else f"{value * 1e3:.2f}")
        print(f"| {label} | " + " | ".join(cells) + " |")
    print("\nstages overlap where one calls another (the force terms and the exact rod peaks "
          "inside the method's own part); the method's own part: " + "; ".join(f"{m}: {STAGES_OF[m][1]} ({STAGES_OF[m][0]})"
                                                 for m in methods if m in STAGES_OF))
    print(f"load average {os.getloadavg()[0]:.1f} at the end")


def reply_of(size: int, _budget_s: float) -> bytes:
    """``size`` bytes: a worker task for ``hop_table`` (module-level: it is pickled by name)."""
    return b"x" * size


def hop_table(calls: int = 200, sizes: tuple = (1, 333_000)) -> None:
    """Print the round trip (ms, median of ``calls``) of a task whose answer is ``sizes`` bytes
    (a replan's is about 333 kB at 5 ms samples) through a worker pool as the service runs it
    (``execution.WorkerPool.run``: the thread, the pipes and the pickles, no HTTP)."""
    import anyio

    from benchmarks.replan import reply_of     # by its module's name, not __main__'s
    from service.execution import WorkerPool

    pool = WorkerPool(1, 4, 1500.0, spares=0)
    pool.start()
    try:
        while not pool.status()["ready"]:
            time.sleep(0.1)
        print(f"server idle {wait_until_idle():.1f} s after ready, load average "
              f"{os.getloadavg()[0]:.1f}\n\n| answer (bytes) | round trip p50 (ms) |\n| --- | --- |")

        async def round_trips(size: int) -> list[float]:
            walls = []
            for _ in range(calls):
                started = time.perf_counter()
                await pool.run(reply_of, (size,), time.perf_counter() + 10.0)
                walls.append(time.perf_counter() - started)
            return walls

        for size in sizes:
            print(f"| {size} | {statistics.median(anyio.run(round_trips, size)) * 1e3:.3f} |")
    finally:
        pool.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--replans", type=int, default=10)
    parser.add_argument("--sample-time", type=float, default=None,
                        help="s: the replans' sample_time (default: the API's, 5 ms)")
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument("--cpu", action="store_true",
                        help="only the CPU time of each replan in this process (cpu_table)")
    parser.add_argument("--stages", action="store_true",
                        help="where a replan's CPU time goes, stage by stage (stages_table)")
    parser.add_argument("--hop", action="store_true",
                        help="the worker hand-off's round trip by answer size (hop_table)")
    arguments = parser.parse_args()
    methods = tuple(arguments.methods.split(","))
    if arguments.hop:
        hop_table()
    elif arguments.stages:
        stages_table(arguments.replans, arguments.sample_time, methods)
    elif arguments.cpu:
        cpu_table(arguments.replans, arguments.sample_time, methods)
    else:
        replan_table(arguments.replans, arguments.sample_time, methods)


if __name__ == "__main__":
    main()
