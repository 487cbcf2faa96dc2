"""The shapes a newcomer tries first: accepted where they mean one thing, refused with the shape
expected (and an example) where they do not."""

from __future__ import annotations

import numpy as np
import pytest

from application.schemas.simulate import SimulateRequest, SoilSpec
from tests import oracles

ROWS = [[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491], [0.2, -1.2, -0.8]]


def columns(rows, names):
    return {name: [row[k] for row in rows] for k, name in enumerate(names)}


def test_kinematics_takes_joint_rows_as_the_columns_they_transpose_to(client, machine):
    by_rows = client.post("/kinematics", json={"joints": ROWS, "points": True})
    by_columns = client.post("/kinematics", json={
        "joints": columns(ROWS, ("boom", "stick", "bucket")), "points": True})
    assert by_rows.status_code == 200, by_rows.text
    assert by_rows.json() == by_columns.json()
    lengths = by_rows.json()["cylinders"]  # against the lengths from plain vector geometry
    np.testing.assert_allclose(np.stack([lengths[n]["length"] for n in ("boom", "stick", "bucket")],
                                        axis=1), oracles.cylinder_lengths(machine, np.array(ROWS)),
                               atol=1e-9)


def test_kinematics_takes_cylinder_and_tip_rows(client):
    joints = client.post("/kinematics", json={"joints": ROWS}).json()
    lengths = [[joints["cylinders"][n]["length"][k] for n in ("boom", "stick", "bucket")]
               for k in range(len(ROWS))]
    back = client.post("/kinematics", json={"cylinders": lengths}).json()
    np.testing.assert_allclose([[back["joints"][n]["angle"][k] for n in ("boom", "stick", "bucket")]
                                for k in range(len(ROWS))], ROWS, atol=1e-9)
    poses = [[joints["tip"][n][k] for n in ("x", "y", "bucket_angle")] for k in range(len(ROWS))]
    back = client.post("/kinematics", json={"tip": poses}).json()
    np.testing.assert_allclose([[back["joints"][n]["angle"][k] for n in ("boom", "stick", "bucket")]
                                for k in range(len(ROWS))], ROWS, atol=1e-9)


@pytest.mark.parametrize("joints, words", [
    ([[0.0, -1.5]], ["row 0", "[boom, stick, bucket]", "3 numbers"]),
    ("0, -1.5, -1", ["expected an object with the fields boom, stick, bucket", "e.g.",
                     "or rows [["]),
])
def test_a_wrong_joint_batch_shape_states_the_shape_expected(client, joints, words):
    error = client.post("/kinematics", json={"joints": joints}).json()["error"]
    assert error["field"] == "joints"
    assert all(word in error["message"] for word in words), error["message"]


def test_one_max_speed_and_max_acceleration_apply_to_every_cylinder(client):
    body = {"scenario": "paper-digging", "sample_time": 0.01}
    scalar = client.post("/plan", json={**body, "limits": {"max_speed": 0.2,
                                                           "max_acceleration": 0.6}}).json()
    vector = client.post("/plan", json={**body, "limits": {
        "max_speed": {"boom": 0.2, "stick": 0.2, "bucket": 0.2},
        "max_acceleration": {"boom": 0.6, "stick": 0.6, "bucket": 0.6}}}).json()
    assert scalar["summary"] == vector["summary"]
    for name, peak in scalar["summary"]["cylinders"].items():
        assert (peak["max_speed"], peak["max_acceleration"]) == (0.2, 0.6)
        speeds = np.abs(scalar["cylinders"][name]["velocity"])
        assert speeds.max() <= 0.2 * (1 + 1e-9)
    error = client.post("/plan", json={**body, "limits": {"max_speed": -1}}).json()["error"]
    assert error["field"] == "limits.max_speed" and "[1e-06, 1000]" in error["message"]


def test_soil_as_a_category_string_is_that_category():
    given = SimulateRequest.model_validate({"plan": {"scenario": "paper-digging"}, "soil": "II"})
    assert given.soil == SoilSpec(category="II")


def test_soil_strings_and_shapes_the_service_refuses(client):
    error = client.post("/simulate", json={"plan": {"scenario": "paper-digging"},
                                           "soil": "V"}).json()["error"]
    assert error["field"] == "soil.category" and "'II'" in error["message"]
    error = client.post("/simulate", json={"plan": {"scenario": "paper-digging"},
                                           "soil": 2}).json()["error"]
    assert error["field"] == "soil" and 'e.g. "II"' in error["message"]


def test_a_plan_body_sent_to_simulate_is_told_to_wrap_it(client):
    answer = client.post("/simulate", json={"scenario": "paper-digging", "method": "lspb"})
    assert answer.status_code == 422
    assert 'takes it as its "plan"' in answer.json()["error"]["message"]


def test_angles_that_look_like_degrees_get_a_hint(client):
    answer = client.post("/plan", json={"path": {"kind": "joint",
                                                 "waypoints": [[0, -90, -60], [20, -60, -20]]}})
    error = answer.json()["error"]
    assert answer.status_code == 422 and error["field"] == "path.waypoints.0.1"
    assert "looks like degrees" in error["message"] and "-1.5708 rad" in error["message"]
    error = client.post("/kinematics", json={"joints": [[0.5, -1.5, -1.0]]}).json()
    assert "error" not in error  # angles within a turn get no hint


@pytest.mark.parametrize("path, words", [
    ([[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491]],
     ['expected an object with a "kind" (joint, levelling', 'e.g. {"kind": "joint"']),
    ({"waypoints": [[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491]]},
     ['give the path\'s "kind"', "joint, levelling, digging, cartesian", "e.g."]),
])
def test_a_path_of_the_wrong_shape_states_the_shape_expected(client, path, words):
    error = client.post("/plan", json={"path": path}).json()["error"]
    assert error["field"] == "path"
    assert all(word in error["message"] for word in words), error["message"]
