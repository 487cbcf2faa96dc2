"""`/plan` latency through the ASGI app (TestClient, in process): median of repeated calls.

    python -m benchmarks.plan_latency [--calls 50]

Prints a table: case, samples, planned duration, median / p90 latency of the whole request
(validation, planning, serialisation), and the planner alone.
"""

from __future__ import annotations

import argparse
import statistics

from fastapi.testclient import TestClient

from application.convert import plan_problem
from application.schemas.plan import PlanRequest
from planning.planners import plan
from service.app import create_app
from service.settings import Settings
from benchmarks.timing import timed

CASES = {
    "joint rest-to-rest, Ts 5 ms": {
        "path": {"kind": "joint", "waypoints": [[0.0, -1.5708, -1.0472], [0.3491, -1.0472,
                                                                          -0.3491]]}},
    "joint 3 waypoints, Ts 5 ms": {
        "path": {"kind": "joint", "waypoints": [[0.0, -1.5708, -1.0472], [0.3491, -1.0472,
                                                                          -0.3491],
                                                [-0.1745, -1.7453, -1.5708]]}},
    "joint, 8 s at 5 ms (1,601 samples)": {
        "path": {"kind": "joint", "waypoints": [[0.0, -1.5708, -1.0472], [0.3491, -1.0472,
                                                                          -0.3491]]},
        "duration": 8.0},
}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--calls", type=int, default=50)
    args = parser.parse_args()
    app = create_app(Settings.from_environment(log_level="warning"))
    client = TestClient(app)
    print(f"{'case':38s} {'samples':>8s} {'T (s)':>7s} {'/plan p50 (ms)':>15s} "
          f"{'p90 (ms)':>9s} {'planner p50 (ms)':>17s}")
    for name, body in CASES.items():
        response = client.post("/plan", json=body)
        response.raise_for_status()
        summary = response.json()["summary"]
        http = sorted(timed(lambda: client.post("/plan", json=body), args.calls))
        request = PlanRequest.model_validate(body)
        machine = app.state.catalog.get("boreks2201")
        problem = plan_problem(request, machine, app.state.settings)
        alone = timed(lambda: plan(problem, request.method), args.calls)
        print(f"{name:38s} {summary['sample_count']:8d} {summary['duration']:7.3f} "
              f"{statistics.median(http) * 1e3:15.2f} {http[int(0.9 * len(http))] * 1e3:9.2f} "
              f"{statistics.median(alone) * 1e3:17.2f}")
    floor = sorted(timed(lambda: client.get("/healthz"), args.calls))
    print(f"{'GET /healthz (TestClient floor)':38s} {'':8s} {'':7s} "
          f"{statistics.median(floor) * 1e3:15.2f} {floor[int(0.9 * len(floor))] * 1e3:9.2f}")


if __name__ == "__main__":
    main()
