"""Why `/plan` answers with orjson from numpy: the response encodings side by side.

    python -m benchmarks.serialization [--calls 30]

Encodes the same 1,601-sample plan (8 s at 5 ms) four ways and prints the median time of each:
orjson straight from numpy (what the service does), validating through the pydantic response model
then dumping it, pydantic built from lists, and the standard library's json. Then the other answer
shapes the service offers: CSV (``Accept: text/csv``) and the ROS JointTrajectory JSON.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import orjson

from application.answers import render
from application.convert import plan_payload
from application.schemas.plan import PlanRequest, PlanResponse
from planning.machine.catalog import MachineCatalog
from planning.planners import plan
from planning.planners.problem import JointPath, PlanProblem, RodLimits
from benchmarks.timing import median_ms


def to_lists(value):
    if isinstance(value, dict):
        return {k: to_lists(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--calls", type=int, default=30)
    args = parser.parse_args()
    machine = MachineCatalog().get("boreks2201")
    waypoints = np.array([[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491]])
    result = plan(PlanProblem(machine, JointPath(waypoints), RodLimits.of(machine), duration=8.0),
                  "quintic")
    request = PlanRequest.model_validate({"path": {"kind": "joint",
                                                   "waypoints": waypoints.tolist()}})
    payload = plan_payload(machine, result, request)
    size = len(orjson.dumps(payload, option=orjson.OPT_SERIALIZE_NUMPY))
    rows = {
        "orjson from numpy (service)": lambda: orjson.dumps(payload,
                                                            option=orjson.OPT_SERIALIZE_NUMPY),
        "lists -> pydantic model -> JSON": lambda: PlanResponse.model_validate(
            to_lists(payload)).model_dump_json(),
        "lists -> orjson": lambda: orjson.dumps(to_lists(payload)),
        "lists -> stdlib json": lambda: json.dumps(to_lists(payload)),
        "CSV (Accept: text/csv)": lambda: render(payload, "plan", "columns", "csv"),
        "JointTrajectory JSON": lambda: render(payload, "plan", "joint_trajectory", "json"),
    }
    print(f"plan: {result.joints.t.size} samples, {size / 1e3:.0f} kB of JSON")
    print(f"{'encoding':34s} {'median (ms)':>12s}")
    timings = {name: median_ms(call, args.calls) for name, call in rows.items()}
    base = timings["orjson from numpy (service)"]
    for name, ms in timings.items():
        print(f"{name:34s} {ms:12.2f}   ({ms / base:.1f}x)")


if __name__ == "__main__":
    main()
