"""CSV and ROS JointTrajectory answers of /plan and /simulate, against their JSON answers."""

import csv
import io

import numpy as np
import pinocchio as pin
import pytest

from application.schemas.plan import PlanResponse, RosJointTrajectory
from application.schemas.simulate import SimulateResponse
from planning.simulation.multibody import build_model
from service.responses import NotAcceptable, negotiate

JOINTS = ("boom", "stick", "bucket")
CSV = {"Accept": "text/csv"}


def table(text: str) -> tuple[list[str], np.ndarray]:
    rows = list(csv.reader(io.StringIO(text)))
    return rows[0], np.array(rows[1:], dtype=float)


def series(node: dict, samples: int, prefix: str = "") -> dict[str, list]:
    """Every per-sample series (a list of ``samples`` numbers) of a JSON answer, by JSON path."""
    found = {}
    for key, value in node.items():
        if isinstance(value, dict):
            found.update(series(value, samples, f"{prefix}{key}."))
        elif isinstance(value, list) and len(value) == samples:
            found[f"{prefix}{key}"] = value
    return found


def assert_columns_are_the_series(column: dict, payload: dict) -> None:
    """The CSV holds exactly the answer's per-sample series, named by JSON path, equal values."""
    expected = series(payload, len(payload["t"]))
    assert set(column) == set(expected)
    for path, values in expected.items():
        np.testing.assert_array_equal(column[path], values, err_msg=path)


@pytest.fixture(scope="module")
def digging(client):
    body = {"scenario": "paper-digging", "method": "lspb"}
    return body, client.post("/plan", json=body).json()


@pytest.fixture(scope="module")
def simulated(client):
    body = {"plan": {"scenario": "paper-levelling", "sample_time": 0.01}}
    return body, SimulateResponse.model_validate(client.post("/simulate", json=body).json())


@pytest.mark.parametrize("accept, media", [
    (None, "json"), ("", "json"), ("*/*", "json"), ("text/csv", "csv"), ("text/*", "csv"),
    ("application/json, text/csv;q=0.5", "json"), ("application/json;q=0.4, text/csv", "csv"),
    ("text/csv;q=0, */*", "json"), ("text/html,application/xhtml+xml,*/*;q=0.8", "json"),
    ("TEXT/CSV", "csv"), ("text/csv; charset=utf-8", "csv"), ("text/csv;q = 0.9, */*;q=0.5", "csv"),
    ("text/csv;q=2, application/json", "json"), ("text/csv;q=0.5x, application/json;q=0.1", "json"),
    (",,,;", "json"), ("text/csv;q=nan", "json")])
def test_accept_negotiation(accept, media):
    assert negotiate(accept) == media


@pytest.mark.parametrize("accept", ["application/xml", "text/csv;q=0, application/json;q=0",
                                    "image/png, text/html"])
def test_unacceptable_media_is_refused(client, accept):
    with pytest.raises(NotAcceptable):
        negotiate(accept)
    answer = client.post("/plan", json={"scenario": "paper-digging"}, headers={"Accept": accept})
    assert answer.status_code == 406
    error = answer.json()["error"]
    assert error["code"] == "not_acceptable" and error["field"] == "Accept"
    assert error["limit"] == ["application/json", "text/csv"]


def test_plan_csv_holds_the_json_samples_with_units(client, digging):
    body, plan = digging
    answer = client.post("/plan", json=body, headers=CSV)
    assert answer.status_code == 200 and answer.headers["content-type"].startswith("text/csv")
    header, data = table(answer.text)
    assert header[0] == "t [s]" and "cylinders.boom.velocity [m/s]" in header
    assert "joints.bucket.jerk [rad/s^3]" in header and "tip.bucket_angle [rad]" in header
    assert all(name.endswith("]") and " [" in name for name in header)
    assert data.shape == (plan["summary"]["sample_count"], len(header))
    column = {name.split(" [")[0]: data[:, i] for i, name in enumerate(header)}
    assert_columns_are_the_series(column, plan)


def test_plan_joint_trajectory_is_the_planned_motion(client, digging):
    body, plan = digging
    answer = client.post("/plan", json={**body, "format": "joint_trajectory"})
    trajectory = RosJointTrajectory.model_validate(answer.json())
    assert trajectory.joint_names == list(JOINTS)
    assert len(trajectory.points) == plan["summary"]["sample_count"]
    for quantity, key in (("positions", "angle"), ("velocities", "velocity"),
                          ("accelerations", "acceleration")):
        values = np.array([getattr(p, quantity) for p in trajectory.points])
        np.testing.assert_array_equal(values, np.column_stack([plan["joints"][n][key]
                                                               for n in JOINTS]))
    times = np.array([p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec
                      for p in trajectory.points])
    assert all(0 <= p.time_from_start.nanosec < 1_000_000_000 for p in trajectory.points)
    np.testing.assert_allclose(times, plan["t"], atol=1e-9)
    assert all(p.effort == [] for p in trajectory.points)


@pytest.mark.parametrize("duration", [1.0 + 4e-10, 1.0 + 1.9e-9, 1.0 + 2.1e-9, 1.0 - 1e-12])
def test_joint_trajectory_times_strictly_increase_for_any_duration(client, duration):
    """A duration just past a whole number of samples: the last sample is at the duration and
    no two points share a time_from_start (ROS trajectory controllers refuse that), though it
    counts whole nanoseconds; such a last interval used to be kept down to 1e-10 s long."""
    body = {"path": {"kind": "joint", "waypoints": [[0.0, -1.5708, -1.0472], [0.01, -1.5, -1.0]]},
            "duration": duration, "sample_time": 0.1}
    plan = client.post("/plan", json=body).json()
    t = np.array(plan["t"])
    assert t[-1] == duration and np.all(np.diff(t) >= 2e-9)
    assert np.all(np.diff(t) <= 0.1 * (1 + 1e-9) + 2e-9)
    points = client.post("/plan", json={**body, "format": "joint_trajectory"}).json()["points"]
    stamps = [(p["time_from_start"]["sec"], p["time_from_start"]["nanosec"]) for p in points]
    assert len(stamps) == t.size and all(a < b for a, b in zip(stamps, stamps[1:]))
    assert stamps[-1] == divmod(round(duration * 1e9), 1_000_000_000)


def test_simulation_csv_matches_its_json(client, simulated):
    body, result = simulated
    header, data = table(client.post("/simulate", json=body, headers=CSV).text)
    column = {name.split(" [")[0]: data[:, i] for i, name in enumerate(header)}
    assert data.shape[0] == len(result.t)
    assert_columns_are_the_series(column, result.model_dump())
    assert "cylinders.stick.pressure_piston [Pa]" in header and "joints.boom.effort [N m]" in header
    for name in JOINTS:
        np.testing.assert_allclose(column[f"cylinders.{name}.error"],
                                   getattr(result.cylinders, name).error, rtol=1e-11, atol=1e-15)
    np.testing.assert_allclose(column["tip.error_y"], result.tip.error_y, rtol=1e-11, atol=1e-15)


def test_simulation_joint_trajectory_is_the_simulated_motion(client, machine, simulated):
    body, result = simulated
    trajectory = RosJointTrajectory.model_validate(
        client.post("/simulate", json={**body, "format": "joint_trajectory"}).json())
    t = np.array(result.t)
    q = np.array([p.positions for p in trajectory.points])
    qd = np.array([p.velocities for p in trajectory.points])
    effort = np.array([p.effort for p in trajectory.points])
    np.testing.assert_array_equal(q, np.column_stack([getattr(result.joints, n).actual
                                                      for n in JOINTS]))
    # Rates, from rod velocity through dL/dtheta, against finite differences of the angles.
    differences = np.gradient(q, t, axis=0)
    scale = np.abs(differences).max(axis=0)
    assert np.abs(qd - differences)[1:-1].max(axis=0) == pytest.approx(0, abs=0.05 * scale.max())
    # Effort at the start, where the arm is held still, is the gravity torque (Pinocchio).
    model = build_model(machine)
    gravity = pin.computeGeneralizedGravity(model, model.createData(), q[0])
    np.testing.assert_allclose(effort[0], gravity, rtol=1e-6)


def test_simulate_refuses_a_format_on_the_nested_plan(client):
    answer = client.post("/simulate", json={"plan": {"scenario": "paper-digging",
                                                      "format": "joint_trajectory"}})
    error = answer.json()["error"]
    assert answer.status_code == 422 and error["field"] == "plan.format"
    assert error["value"] == "joint_trajectory" and "columns" in error["message"]


def test_the_spec_documents_both_media_and_shapes(client):
    spec = client.get("/openapi.json").json()
    for path, model in (("/plan", "PlanResponse"), ("/simulate", "SimulateResponse")):
        content = spec["paths"][path]["post"]["responses"]["200"]["content"]
        assert set(content) == {"application/json", "text/csv"}
        shapes = {ref["$ref"].rsplit("/", 1)[1] for ref in content["application/json"]["schema"]
                  ["anyOf"]}
        assert shapes == {model, "RosJointTrajectory"}
        assert "406" in spec["paths"][path]["post"]["responses"]
    PlanResponse.model_json_schema()  # the columns shape still builds
