"""Every endpoint through FastAPI's TestClient, good and bad input."""

import json

import numpy as np
import pytest

from openapi.generate import TARGET, render
from application.schemas.kinematics import KinematicsResponse
from application.schemas.machines import MachineDetail
from application.schemas.diagnostics import (JerkSolverDiagnostics, OptimiserDiagnostics,
                                             ToppraDiagnostics, TrapezoidDiagnostics)
from application.schemas.plan import PlanResponse
from tests import oracles

DIG = [[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491]]


def plan_body(**overrides):
    body = {"path": {"kind": "joint", "waypoints": DIG}}
    body.update(overrides)
    return body


def assert_error(response, status, code, field=None):
    assert response.status_code == status, response.text
    error = response.json()["error"]
    assert error["code"] == code
    assert error["message"]
    if field is not None:
        assert error["field"] == field, error
    return error


def test_health(client):
    assert client.get("/healthz").json() == {"status": "ok"}


def test_machines_list_and_detail(client, machine):
    listing = client.get("/machines").json()
    assert {"id": "boreks2201", "name": machine.name, "estimated": True} in listing
    detail = client.get("/machines/boreks2201").json()
    MachineDetail.model_validate(detail)
    assert set(detail["pins"]) == {"base", "boom", "stick", "bucket"}
    names = {name for pins in detail["pins"].values() for name in pins}
    assert {"O1", "A1", "A2", "B1", "O2", "B2", "C1", "C3", "O3", "C4", "tip"} <= names
    assert detail["cylinders"]["stick"]["max_speed"] == 0.5
    assert detail["joint_limits"]["bucket"] == pytest.approx(machine.joint_limits[2].tolist())
    assert detail["paper_constants"]["theta_b"] == pytest.approx(np.radians(-111.1), abs=1e-3)


def test_unknown_machine_is_404(client):
    assert_error(client.get("/machines/nope"), 404, "unknown_machine", "machine")
    assert_error(client.post("/plan", json=plan_body(machine="nope")), 404, "unknown_machine")


def test_plan_returns_a_valid_quintic(client, machine):
    response = client.post("/plan", json=plan_body())
    assert response.status_code == 200
    body = response.json()
    PlanResponse.model_validate(body)
    t = np.array(body["t"])
    assert t[0] == 0 and t[-1] == pytest.approx(body["summary"]["duration"])
    q = np.column_stack([body["joints"][n]["angle"] for n in ("boom", "stick", "bucket")])
    lengths = np.column_stack([body["cylinders"][n]["length"] for n in ("boom", "stick", "bucket")])
    assert np.abs(lengths - oracles.cylinder_lengths(machine, q)).max() < 1e-9
    assert q[0] == pytest.approx(DIG[0]) and q[-1] == pytest.approx(DIG[1])
    for name, peak in body["summary"]["cylinders"].items():
        speed = np.abs(body["cylinders"][name]["velocity"]).max()
        assert speed <= peak["max_speed"] and peak["max_speed"] == 0.5
    tip = body["tip"]
    assert np.abs(np.column_stack([tip["x"], tip["y"]])
                  - oracles.world_pins(machine, q)["tip"]).max() < 1e-9


def test_plan_with_duration_and_overrides(client):
    body = client.post("/plan", json=plan_body(
        duration=4.0, sample_time=0.01,
        limits={"max_speed": {"stick": 0.3}, "max_acceleration": {"bucket": 0.5}})).json()
    assert body["summary"]["duration"] == 4.0 and len(body["t"]) == 401
    assert body["summary"]["cylinders"]["stick"]["max_speed"] == 0.3
    assert body["summary"]["cylinders"]["bucket"]["max_acceleration"] == 0.5


def test_too_short_duration_names_the_shortest(client):
    shortest = client.post("/plan", json=plan_body()).json()["summary"]["duration"]
    error = assert_error(client.post("/plan", json=plan_body(duration=0.2)), 422, "infeasible",
                         "duration")
    assert error["limit"] == pytest.approx(shortest)
    assert "shortest feasible duration" in error["message"]


BAD_PLANS = [
    (plan_body(method="nope"), "method"),
    (plan_body(path={"kind": "spiral", "waypoints": DIG}), "path.kind"),
    (plan_body(path={"kind": "joint", "waypoints": [DIG[0]]}), "path.waypoints"),
    (plan_body(path={"kind": "joint", "waypoints": [[0, 1], [0, 2]]}), "path.waypoints.0"),
    (plan_body(duration=-1), "duration"),
    (plan_body(duration=0), "duration"),
    (plan_body(sample_time=0), "sample_time"),
    (plan_body(extra=1), "extra"),
    (plan_body(start_velocity={"boom": "fast"}), "start_velocity.boom"),
    (plan_body(limits={"max_speed": {"boom": -0.1}}), "limits.max_speed.boom"),
]


@pytest.mark.parametrize("body, field", BAD_PLANS)
def test_bad_plan_requests_are_422_naming_the_field(client, body, field):
    assert_error(client.post("/plan", json=body), 422, "invalid_request", field)


def test_nan_and_infinity_are_refused(client):
    for literal in ("NaN", "Infinity", "-Infinity"):
        text = json.dumps(plan_body()).replace("-1.5708", literal, 1)
        response = client.post("/plan", content=text, headers={"content-type": "application/json"})
        assert_error(response, 422, "invalid_request", "path.waypoints.0.1")


def test_planning_errors_are_422_naming_the_field(client):
    out_of_range = plan_body(path={"kind": "joint", "waypoints": [DIG[0], [3.0, -1.0, -0.3]]})
    error = assert_error(client.post("/plan", json=out_of_range), 422, "unreachable",
                         "path.waypoints.1.0")
    assert len(error["limit"]) == 2
    assert_error(client.post("/plan", json=plan_body(limits={"max_speed": {"boom": 0.9}})), 422,
                 "invalid_request", "limits.max_speed.boom")
    assert_error(client.post("/plan", json=plan_body(duration=3000, sample_time=1e-4)), 422,
                 "invalid_request", "sample_time")
    assert_error(client.post("/plan", json=plan_body(start_velocity={"stick": 3.0})), 422,
                 "infeasible", "start_velocity.stick")
    assert_error(client.post("/plan", json=plan_body(
        path={"kind": "joint", "waypoints": [DIG[0], DIG[0]]})), 422, "invalid_request",
        "path.waypoints.1")


def test_kinematics_round_trips(client, machine):
    q = np.array([[0.0, -np.pi / 2, -np.pi / 3], [0.3, -1.0, -2.2]])
    joints = {n: q[:, j].tolist() for j, n in enumerate(("boom", "stick", "bucket"))}
    forward = client.post("/kinematics", json={"joints": joints}).json()
    KinematicsResponse.model_validate(forward)
    assert forward["cylinders"]["bucket"]["length"][0] == pytest.approx(1.544, abs=5e-4)
    lengths = {n: forward["cylinders"][n]["length"] for n in ("boom", "stick", "bucket")}
    back = client.post("/kinematics", json={"cylinders": lengths}).json()
    assert np.array([back["joints"][n]["angle"] for n in lengths]).T == pytest.approx(q, abs=1e-9)
    tip = forward["tip"]
    again = client.post("/kinematics", json={"tip": tip}).json()
    assert np.array([again["joints"][n]["angle"] for n in lengths]).T == pytest.approx(q, abs=1e-9)


def test_kinematics_points_draw_the_arm(client, machine):
    q = np.array([[0.0, -np.pi / 2, -np.pi / 3], [0.3, -1.0, -2.2]])
    joints = {n: q[:, j].tolist() for j, n in enumerate(("boom", "stick", "bucket"))}
    answer = client.post("/kinematics", json={"joints": joints, "points": True}).json()
    assert KinematicsResponse.model_validate(answer).points is not None
    reference = oracles.world_pins(machine, q)
    assert set(answer["points"]) == set(reference)
    for name, xy in reference.items():
        assert np.column_stack([answer["points"][name]["x"], answer["points"][name]["y"]]) \
            == pytest.approx(xy, abs=1e-12)
    assert client.post("/kinematics", json={"joints": joints}).json()["points"] is None


@pytest.mark.parametrize("body, status, code, field", [
    ({}, 422, "invalid_request", ""),
    ({"joints": {"boom": [0.0], "stick": [-1.0], "bucket": [-1.0]},
      "tip": {"x": [1.0], "y": [0.0], "bucket_angle": [0.0]}}, 422, "invalid_request", ""),
    ({"joints": {"boom": [0.0, 0.1], "stick": [-1.0], "bucket": [-1.0]}}, 422, "invalid_request", ""),
    ({"joints": {"boom": [2.0], "stick": [-1.0], "bucket": [-1.0]}}, 422, "unreachable",
     "joints.boom.0"),
    ({"cylinders": {"boom": [1.4], "stick": [3.0], "bucket": [1.5]}}, 422, "unreachable",
     "cylinders.stick.0"),
    ({"tip": {"x": [20.0], "y": [0.0], "bucket_angle": [0.0]}}, 422, "unreachable", "tip.0"),
    ({"joints": {"boom": [], "stick": [], "bucket": []}}, 422, "invalid_request", "joints.boom"),
])
def test_bad_kinematics_requests(client, body, status, code, field):
    error = assert_error(client.post("/kinematics", json=body), status, code)
    assert error["field"] == field or (field == "" and error["field"] in ("", None))


def test_unknown_route_uses_the_error_format(client):
    assert_error(client.get("/nope"), 404, "not_found")


def test_committed_openapi_matches_the_app():
    assert TARGET.read_text() == render(), "run `make openapi` and commit openapi/openapi.json"


def test_operation_ids_are_stable(client):
    spec = client.get("/openapi.json").json()
    ids = {op["operationId"] for path in spec["paths"].values() for op in path.values()}
    assert {"list_machines", "get_machine", "convert_kinematics", "plan_trajectory",
            "health"} <= ids


def test_every_schema_field_is_described(client):
    """Every property of every schema carries a description (units for quantities)."""
    spec = client.get("/openapi.json").json()
    missing = [f"{schema_name}.{name}"
               for schema_name, schema in spec["components"]["schemas"].items()
               if schema_name not in ("HTTPValidationError", "ValidationError")
               for name, field in schema.get("properties", {}).items()
               if not field.get("description")]
    assert not missing, missing


def test_scenarios_list_and_plan_by_name(ready_client, machine):
    client = ready_client
    listing = client.get("/scenarios").json()
    names = {entry["name"] for entry in listing}
    assert {"paper-digging", "paper-levelling"} <= names
    for entry in listing:
        by_name = client.post("/plan", json={"scenario": entry["name"], "sample_time": 0.02})
        assert by_name.status_code == 200, by_name.text
        by_body = client.post("/plan", json={**entry["request"], "sample_time": 0.02})
        assert by_name.json()["t"] == by_body.json()["t"]
        # the request as listed is the preset's own fields: any method plans it (a full dump
        # stated start_acceleration 0, which toppra and lspb refuse)
        assert set(entry["request"]) == {"machine", "method", "path"}
        for method in ("toppra", "lspb"):
            other = client.post("/plan", json={**entry["request"], "method": method,
                                               "sample_time": 0.02})
            assert other.status_code == 200, other.text
        summary = by_name.json()["summary"]
        assert summary["scenario"] == entry["name"] and summary["max_path_error"] < 1e-8
    lspb = client.post("/plan", json={"scenario": "paper-digging", "method": "lspb"}).json()
    assert lspb["summary"]["method"] == "lspb"
    assert_error(client.post("/plan", json={"scenario": "nope"}), 404, "unknown_scenario",
                 "scenario")


@pytest.mark.parametrize("path", [
    {"kind": "levelling", "start": [3.5, -1.1], "end": [1.0, -1.1], "bucket_angle": -2.4435},
    {"kind": "digging", "start": [3.6, -1.1], "end": [1.6, -1.1], "depth": 0.5,
     "bucket_angle": [-1.92, -3.14]},
    {"kind": "cartesian", "waypoints": [[3.5, -1.1, -2.4], [2.5, -1.4, -2.6], [1.5, -1.1, -2.9]]},
    {"kind": "cartesian", "interpolation": "segments",
     "waypoints": [[3.5, -1.1, -2.4], [2.5, -1.4, -2.6], [1.5, -1.1, -2.9]]},
])
@pytest.mark.parametrize("method", ["quintic", "lspb"])
def test_cartesian_path_kinds(client, machine, path, method):
    response = client.post("/plan", json={"method": method, "path": path})
    assert response.status_code == 200, response.text
    body = response.json()
    PlanResponse.model_validate(body)
    q = np.column_stack([body["joints"][n]["angle"] for n in ("boom", "stick", "bucket")])
    tip = oracles.world_pins(machine, q)["tip"]
    start = path.get("start", path.get("waypoints", [[0, 0]])[0][:2])
    assert tip[0] == pytest.approx(start, abs=1e-9)
    for name, peak in body["summary"]["cylinders"].items():
        assert peak["peak_speed"] <= peak["max_speed"]
        assert peak["peak_acceleration"] <= peak["max_acceleration"]


def test_unreachable_path_names_the_point(client):
    error = assert_error(client.post("/plan", json={"path": {
        "kind": "levelling", "start": [6.0, -1.1], "end": [1.0, -1.1], "bucket_angle": -2.44}}),
        422, "unreachable", "path")
    assert error["value"] == pytest.approx([6.0, -1.1])
    assert_error(client.post("/plan", json={"path": {
        "kind": "cartesian", "waypoints": [[3.5, -1.1, -2.4], [3.5, -1.1, -2.4]]}}),
        422, "invalid_request", "path.waypoints.1")
    assert_error(client.post("/plan", json={"path": {
        "kind": "digging", "start": [3.6, -1.1], "end": [1.6, -1.1], "bucket_angle": [0, 0]}}),
        422, "invalid_request", "path.depth")


def test_min_jerk_through_the_api(ready_client):
    client = ready_client
    body = client.post("/plan", json={"scenario": "paper-digging", "method": "min_jerk",
                                      "sample_time": 0.01}).json()
    summary = PlanResponse.model_validate(body).summary
    assert summary.method == "min_jerk"
    diagnostics = summary.diagnostics
    assert isinstance(diagnostics.solver[0], OptimiserDiagnostics)
    assert diagnostics.solver[0].status == "Solve_Succeeded"
    assert diagnostics.jerk_cost > 0 and diagnostics.time_cost > 0
    assert diagnostics.toppra is None and diagnostics.trapezoids is None
    slower = client.post("/plan", json={"scenario": "paper-digging", "method": "min_jerk",
                                        "time_weight": 10.0, "sample_time": 0.01}).json()
    assert PlanResponse.model_validate(slower).summary.duration > summary.duration


@pytest.mark.parametrize("method, own", [
    ("quintic", ()), ("lspb", ("trapezoids",)), ("toppra", ("toppra",)),
    ("min_jerk", ("solver", "jerk_cost", "time_cost")), ("jerk_limited", ("solver",))])
def test_every_method_reports_its_own_typed_diagnostics(ready_client, method, own):
    """``summary.diagnostics`` read as the typed schema: each method's own fields, and what they
    say agrees with the motion returned (a kinematic plan at its shortest duration, which the
    reports describe)."""
    answer = ready_client.post("/plan", json={"scenario": "paper-levelling", "method": method,
                                              "sample_time": 0.01,
                                              "limits": {"dynamics": False}})
    assert answer.status_code == 200, answer.text
    summary = PlanResponse.model_validate(answer.json()).summary
    diagnostics = summary.diagnostics
    method_fields = {"toppra", "trapezoids", "solver", "jerk_cost", "time_cost"}
    assert {name for name in method_fields if getattr(diagnostics, name) is not None} == set(own)
    switches = np.asarray(diagnostics.switch_times or [])
    assert np.all(np.diff(switches) > 0) and np.all((switches > 0) & (switches < summary.duration))
    if method == "toppra":
        (report,) = diagnostics.toppra
        assert isinstance(report, ToppraDiagnostics) and report.worst_ratio <= 1.0
        # toppra's law is the plan (never retimed here): its duration is the plan's
        assert report.retimed_by == 1.0 and report.toppra_duration == pytest.approx(
            summary.duration, rel=1e-12)
    if method == "lspb":
        (trapezoid,) = diagnostics.trapezoids
        assert isinstance(trapezoid, TrapezoidDiagnostics)
        # the path parameter covers 0..1: the area under the trapezoid of s' is 1
        blend = trapezoid.blend_fraction * summary.duration
        brake = trapezoid.cruise_rate / trapezoid.brake_acceleration
        assert trapezoid.cruise_rate * (summary.duration - 0.5 * (blend + brake)) == (
            pytest.approx(1.0, rel=1e-9))
        assert trapezoid.blend_acceleration * blend == pytest.approx(trapezoid.cruise_rate,
                                                                     rel=1e-9)
        # the blend ends and the brake starts where the phases' areas say
        assert trapezoid.blend_end == pytest.approx(0.5 * trapezoid.cruise_rate * blend,
                                                    rel=1e-9)
        assert 1.0 - trapezoid.brake_start == pytest.approx(
            0.5 * trapezoid.cruise_rate * brake, rel=1e-9)
    if method == "jerk_limited":
        (solve,) = diagnostics.solver
        assert isinstance(solve, JerkSolverDiagnostics)
        assert solve.duration == pytest.approx(summary.duration, rel=1e-9)


def test_the_machines_pump_flow_can_limit_a_plan(client):
    free = client.post("/plan", json={"scenario": "paper-digging", "method": "lspb"}).json()
    limited = client.post("/plan", json={"scenario": "paper-digging", "method": "lspb",
                                         "limits": {"use_machine_pump_flow": True}}).json()
    summary = limited["summary"]
    # the delivery (2.2e-3 m^3/s) less the leaks: 3 x (2 x 1e-12 + 1e-13) x (16 - 0.2) MPa
    assert summary["max_pump_flow"] == pytest.approx(2.2e-3 - 3 * 2.1e-12 * 15.8e6)
    assert (summary["peak_pump_flow"] <= summary["max_pump_flow"] * (1 + 1e-9)
            < free["summary"]["peak_pump_flow"])
    assert summary["duration"] > free["summary"]["duration"]
