"""A table of bad requests: each gets a 4xx in the one error format, naming the field at fault."""

import json

import pytest

LEVEL = {"kind": "levelling", "start": [3.5, -1.1], "end": [1.0, -1.1], "bucket_angle": -2.44}
JOINT = {"kind": "joint", "waypoints": [[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491]]}
NAN = float("nan")

CASES = [
    # (name, method, url, body, status, code, field)
    ("unknown machine", "GET", "/machines/x", None, 404, "unknown_machine", "machine"),
    ("unknown route", "GET", "/nowhere", None, 404, "not_found", None),
    ("wrong verb", "GET", "/plan", None, 405, "method_not_allowed", None),
    ("empty plan body", "POST", "/plan", {}, 422, "invalid_request", ""),
    ("unknown method", "POST", "/plan", {"method": "magic", "path": JOINT}, 422,
     "invalid_request", "method"),
    ("unknown path kind", "POST", "/plan", {"path": {"kind": "circle"}}, 422, "invalid_request",
     "path.kind"),
    ("unknown scenario", "POST", "/plan", {"scenario": "nope"}, 404, "unknown_scenario",
     "scenario"),
    ("unknown machine in plan", "POST", "/plan", {"machine": "x", "path": JOINT}, 404,
     "unknown_machine", "machine"),
    ("extra field", "POST", "/plan", {"path": JOINT, "speed": 1}, 422, "invalid_request",
     "speed"),
    ("one waypoint", "POST", "/plan", {"path": {**JOINT, "waypoints": JOINT["waypoints"][:1]}},
     422, "invalid_request", "path.waypoints"),
    ("narrow waypoint", "POST", "/plan", {"path": {**JOINT, "waypoints": [[0, 0], [0, 1]]}},
     422, "invalid_request", "path.waypoints.0"),
    ("wide waypoint", "POST", "/plan", {"path": {**JOINT, "waypoints": [[0, 0, 0, 0]] * 2}},
     422, "invalid_request", "path.waypoints.0"),
    ("too many waypoints", "POST", "/plan", {"path": {**JOINT, "waypoints": [[0, -1, -1]] * 1001}},
     422, "invalid_request", "path.waypoints"),
    ("NaN waypoint", "POST", "/plan", {"path": {**JOINT, "waypoints": [[NAN, -1, -1], [0, -1, -2]]}},
     422, "invalid_request", "path.waypoints.0.0"),
    ("infinite duration", "POST", "/plan", {"path": JOINT, "duration": float("inf")}, 422,
     "invalid_request", "duration"),
    ("negative duration", "POST", "/plan", {"path": JOINT, "duration": -2}, 422,
     "invalid_request", "duration"),
    ("zero sample time", "POST", "/plan", {"path": JOINT, "sample_time": 0}, 422,
     "invalid_request", "sample_time"),
    ("too many samples", "POST", "/plan", {"path": JOINT, "duration": 3000, "sample_time": 1e-4},
     422, "invalid_request", "sample_time"),
    ("waypoint out of range", "POST", "/plan",
     {"path": {**JOINT, "waypoints": [[0, -1.5, -1.0], [0, -0.1, -1.0]]}}, 422, "unreachable",
     "path.waypoints.1.1"),
    ("repeated waypoint", "POST", "/plan",
     {"path": {**JOINT, "waypoints": [[0, -1.5, -1.0], [0, -1.5, -1.0]]}}, 422,
     "invalid_request", "path.waypoints.1"),
    ("duration too short", "POST", "/plan", {"path": JOINT, "duration": 0.1}, 422, "infeasible",
     "duration"),
    ("boundary speed over the rod limit", "POST", "/plan",
     {"path": JOINT, "start_velocity": {"stick": 5.0}}, 422, "infeasible", "start_velocity.stick"),
    ("limit override above machine", "POST", "/plan",
     {"path": JOINT, "limits": {"max_speed": {"boom": 2.0}}}, 422, "invalid_request",
     "limits.max_speed.boom"),
    ("negative limit", "POST", "/plan", {"path": JOINT, "limits": {"max_acceleration":
                                                                   {"stick": -1}}},
     422, "invalid_request", "limits.max_acceleration.stick"),
    ("zero pump flow", "POST", "/plan", {"path": JOINT, "limits": {"max_pump_flow": 0}}, 422,
     "invalid_request", "limits.max_pump_flow"),
    ("levelling out of reach", "POST", "/plan", {"path": {**LEVEL, "start": [7.0, -1.1]}}, 422,
     "unreachable", "path"),
    ("levelling out of stroke", "POST", "/plan", {"path": {**LEVEL, "start": [3.6, -1.1],
                                                            "bucket_angle": -1.5708}},
     422, "unreachable", "path"),
    ("levelling bad point", "POST", "/plan", {"path": {**LEVEL, "start": [1.0]}}, 422,
     "invalid_request", "path.start"),
    ("digging without depth", "POST", "/plan",
     {"path": {"kind": "digging", "start": [3.6, -1.1], "end": [1.6, -1.1],
               "bucket_angle": [-1.9, -3.1]}}, 422, "invalid_request", "path.depth"),
    ("cartesian bad interpolation", "POST", "/plan",
     {"path": {"kind": "cartesian", "interpolation": "bezier",
               "waypoints": [[3.5, -1.1, -2.4], [2.5, -1.4, -2.6]]}}, 422, "invalid_request",
     "path.interpolation"),
    ("cartesian repeated waypoint", "POST", "/plan",
     {"path": {"kind": "cartesian", "waypoints": [[3.5, -1.1, -2.4], [3.5, -1.1, -2.4]]}}, 422,
     "invalid_request", "path.waypoints.1"),
    ("boundary velocity on a Cartesian path", "POST", "/plan",
     {"path": LEVEL, "start_velocity": {"boom": 0.1}}, 422, "invalid_request", "start_velocity"),
    ("payload over twice the rated bucket", "POST", "/plan",
     {"path": LEVEL, "load": {"payload": 901}}, 422, "invalid_request", "load.payload"),
    ("negative payload", "POST", "/plan", {"path": LEVEL, "load": {"payload": -1}}, 422,
     "invalid_request", "load.payload"),
    ("unknown soil category", "POST", "/plan",
     {"path": LEVEL, "load": {"soil": {"category": "V"}}}, 422, "invalid_request",
     "load.soil.category"),
    ("a soil with a category and a resistance", "POST", "/plan",
     {"path": LEVEL, "load": {"soil": {"category": "II", "specific_cutting_resistance": 1e5}}},
     422, "invalid_request", "load.soil"),
    ("a soil with neither", "POST", "/plan", {"path": LEVEL, "load": {"soil": {}}}, 422,
     "invalid_request", "load.soil"),
    ("a simulated soil with neither", "POST", "/simulate",
     {"plan": {"path": JOINT}, "soil": {"normal_ratio": 0.1}}, 422, "invalid_request", "soil"),
    ("toppra from rest told to start at zero acceleration", "POST", "/plan",
     {"path": JOINT, "method": "toppra", "start_acceleration": {"boom": 0}}, 422,
     "invalid_request", "start_acceleration"),
    ("lspb told to stop at zero rod acceleration", "POST", "/plan",
     {"path": LEVEL, "method": "lspb", "end_rod_acceleration": {"boom": 0}}, 422,
     "invalid_request", "end_rod_acceleration"),
    ("min_jerk told to stop accelerating on a Cartesian path", "POST", "/plan",
     {"path": LEVEL, "method": "min_jerk", "end_acceleration": {"bucket": 0.01}}, 422,
     "invalid_request", "end_acceleration.bucket"),
    ("a quintic from a moving start no duration fits", "POST", "/plan",
     {"path": {"kind": "joint", "waypoints": [[0.6133, -1.99605, 0.007674],
                                              [0.8517, -2.41349, 0.01972]]},
      "limits": {"dynamics": False, "max_retract_speed": {"stick": 0.4945, "bucket": 0.425}},
      "start_velocity": {"boom": 0.7555, "stick": -1.32299, "bucket": 0.038178}}, 422,
     "infeasible", "start_velocity"),
    ("an lspb start acceleration no start rate can hold", "POST", "/plan",
     {"path": {"kind": "levelling", "start": [1.6117985707969358, -1.466001649331778],
               "end": [1.454462138775264, -1.5693113782145125], "bucket_angle": -2.42186913},
      "method": "lspb", "limits": {"dynamics": False, "max_retract_speed": {"boom": 0.1988918}},
      "start_velocity": {"boom": -0.3963285512103576, "stick": -0.49015940711197115,
                         "bucket": 0.8864879583223287},
      "start_acceleration": {"boom": 1.1771994501994896, "stick": 2.506620895665354,
                             "bucket": -3.6838203458648437}}, 422, "infeasible",
     "start_acceleration"),
    ("cut too deep for the soil", "POST", "/plan",
     {"scenario": "paper-digging", "load": {"payload": 200, "soil": {"category": "II"}}}, 422,
     "infeasible", "load"),
    ("kinematics with two inputs", "POST", "/kinematics",
     {"joints": {"boom": [0], "stick": [-1], "bucket": [-1]},
      "cylinders": {"boom": [1.4], "stick": [1.6], "bucket": [1.5]}}, 422, "invalid_request", ""),
    ("kinematics ragged", "POST", "/kinematics",
     {"joints": {"boom": [0, 0.1], "stick": [-1], "bucket": [-1]}}, 422, "invalid_request", ""),
    ("kinematics out of stroke", "POST", "/kinematics",
     {"cylinders": {"boom": [0.5], "stick": [1.6], "bucket": [1.5]}}, 422, "unreachable",
     "cylinders.boom.0"),
    ("kinematics out of range", "POST", "/kinematics",
     {"joints": {"boom": [0], "stick": [0.5], "bucket": [-1]}}, 422, "unreachable",
     "joints.stick.0"),
    ("kinematics out of reach", "POST", "/kinematics",
     {"tip": {"x": [9.0], "y": [0.0], "bucket_angle": [0.0]}}, 422, "unreachable", "tip.0"),
    ("kinematics batch too large", "POST", "/kinematics",
     {"joints": {"boom": [0.0] * 100_001, "stick": [-1.0], "bucket": [-1.0]}}, 422,
     "invalid_request", "joints.boom"),
]


@pytest.mark.parametrize("name, method, url, body, status, code, field", CASES,
                         ids=[case[0] for case in CASES])
def test_bad_request(client, name, method, url, body, status, code, field):
    if body is None:
        response = client.request(method, url)
    else:
        text = json.dumps(body, allow_nan=True)   # NaN and Infinity as JSON clients send them
        response = client.request(method, url, content=text,
                                  headers={"content-type": "application/json"})
    assert response.status_code == status, response.text
    error = response.json()["error"]
    assert error["code"] == code and error["message"]
    if field is not None:
        assert (error["field"] or "") == field, error


def test_malformed_json_is_a_422(client):
    response = client.post("/plan", content="{not json", headers={"content-type":
                                                                   "application/json"})
    assert response.status_code == 422
    assert response.json()["error"]["code"] == "invalid_request"


def test_the_table_is_long_enough():
    assert len(CASES) >= 30


SPEC = json.loads((__import__("pathlib").Path(__file__).parents[2] / "openapi" /
                   "openapi.json").read_text())


def spec_property(schema: str, name: str) -> dict:
    """A property of a request schema in the committed OpenAPI spec (the oracle of the bounds)."""
    prop = SPEC["components"]["schemas"][schema]["properties"][name]
    for variant in prop.get("anyOf", [prop]):
        if variant.get("type") in ("number", "integer"):
            return variant
    return prop


@pytest.mark.parametrize("url, body, schema, name, bound", [
    ("/simulate", {"plan": {"scenario": "paper-digging"}, "payload": 6000},
     "SimulateRequest", "payload", "maximum"),
    ("/plan", {"path": JOINT, "duration": -2}, "PlanRequest", "duration", "minimum"),
])
def test_a_schema_bound_is_the_errors_limit(client, url, body, schema, name, bound):
    """A value past a bound the schema states gets a 422 whose ``limit`` is that bound."""
    error = client.post(url, json=body).json()["error"]
    assert error["field"] == name and error["value"] == body[name]
    assert error["limit"] == spec_property(schema, name)[bound]
    assert error["details"][0]["limit"] == error["limit"]


def test_an_unknown_choice_names_the_choices(client):
    error = client.post("/plan", json={"method": "magic", "path": JOINT}).json()["error"]
    for method in ("quintic", "lspb", "toppra", "min_jerk", "jerk_limited"):
        assert method in error["limit"]


@pytest.mark.parametrize("limit", ["max_speed", "max_acceleration", "max_jerk"])
def test_one_override_for_all_three_outside_its_range_names_the_range(client, limit):
    # found by the attack on a live server: the one-number form's own validator left "limit" null
    error = client.post("/plan", json={"path": JOINT, "method": "jerk_limited",
                                       "limits": {limit: 1e-9}}).json()["error"]
    assert error["field"] == f"limits.{limit}" and error["value"] == 1e-9
    assert error["limit"] == [1e-6, 1e3] and error["details"][0]["limit"] == [1e-6, 1e3]


@pytest.mark.parametrize("body", [
    {"scenario": "paper-levelling", "method": "toppra", "time_weight": 1e6},
    {"scenario": "paper-levelling", "method": "quintic", "time_weight": 1.0},
    {"scenario": "paper-levelling", "method": "lspb", "time_weight": 1.0},
    {"scenario": "paper-levelling", "method": "jerk_limited", "time_weight": 1.0},
    {"scenario": "paper-levelling", "method": "min_jerk", "duration": 3.0, "time_weight": 1.0},
])
def test_a_time_weight_no_plan_can_honour_is_refused_naming_it(client, body):
    """``time_weight`` trades a free min_jerk plan's duration against its jerk: every other
    method, and min_jerk with a duration, used to answer 200 as if it had not been sent (or,
    min_jerk, refuse a feasible duration with the free plan's as limit)."""
    error = client.post("/plan", json=body).json()["error"]
    assert error["code"] == "invalid_request" and error["field"] == "time_weight", error
    assert error["value"] == body["time_weight"]


@pytest.mark.parametrize("text, field, schema, name", [
    ('{"path": {"kind": "joint", "waypoints": [[0, -1.5, NaN], [0.3, -1.2, -1.0]]}}',
     "path.waypoints.0.2", None, None),
    ('{"path": {"kind": "joint", "waypoints": [[0, -1.5, -1], [0.3, -1.2, -1]]}, '
     '"duration": -Infinity}', "duration", "PlanRequest", "duration"),
    ('{"path": {"kind": "joint", "waypoints": [[0, -1.5, -1], [0.3, -1.2, -1]]}, '
     '"load": {"payload": 1e400}}', "load.payload", "LoadSpec", "payload"),
])
def test_a_number_that_is_not_finite_gets_the_fields_range_as_limit(client, text, field, schema,
                                                                    name):
    """NaN and infinities carry no bound in pydantic's error: the limit is the field's range as
    the committed spec states it (the waypoints: the request numbers' +-1e4)."""
    error = client.post("/plan", content=text,
                        headers={"content-type": "application/json"}).json()["error"]
    assert error["field"] == field and "finite" in error["message"]
    if schema is None:
        assert error["limit"] == [-1e4, 1e4]
    else:
        prop = spec_property(schema, name)
        assert error["limit"] == [prop.get("minimum", prop.get("exclusiveMinimum")),
                                  prop.get("maximum", prop.get("exclusiveMaximum"))]


@pytest.mark.parametrize("url, body, field, schema", [
    ("/plan", {"path": JOINT, "limits": {"max_sped": 0.1}}, "limits.max_sped", "LimitOverrides"),
    ("/plan", {"path": JOINT, "zz": 0.1}, "zz", "PlanRequest"),
    ("/simulate", {"plan": {"path": JOINT}, "zz": 0.1}, "zz", "SimulateRequest"),
])
def test_a_field_the_schema_lacks_gets_the_names_it_has_as_limit(client, url, body, field,
                                                                  schema):
    """Every name, not a list cut to a string (the request's 19 names are longer than a
    value's echo)."""
    error = client.post(url, json=body).json()["error"]
    assert error["field"] == field and error["value"] == 0.1
    assert set(error["limit"]) == set(SPEC["components"]["schemas"][schema]["properties"])


def test_nesting_past_the_parsers_limit_names_it(client):
    accepted = '{"path": ' + "[" * 199 + "]" * 199 + "}"
    refused = '{"path": ' + "[" * 201 + "]" * 201 + "}"
    answers = [client.post("/plan", content=text, headers={"content-type": "application/json"})
               for text in (accepted, refused)]
    assert "recursion" not in answers[0].json()["error"]["message"]    # read, then refused
    error = answers[1].json()["error"]
    assert answers[1].status_code == 422 and error["field"] == "body" and error["limit"] == 200


@pytest.mark.parametrize("path", [
    {"kind": "joint", "waypoints": [[0.0, -1.5, -1.5], [0.0, -1.5, -1.5], [0.3, -1.2, -1.0]]},
    {"kind": "cartesian", "waypoints": [[3.0, -1.0, -2.4], [3.0, -1.0, -2.4]]},
    {"kind": "cartesian", "waypoints": [[3.0, -1.0, -2.4], [3.0 + 1e-10, -1.0, -2.4]]},
    {"kind": "cylinders", "waypoints": [[1.3, 1.7, 1.2], [1.3, 1.7, 1.2], [1.4, 1.6, 1.3]]},
])
def test_equal_consecutive_waypoints_name_the_one_they_must_differ_from(client, path):
    error = client.post("/plan", json={"path": path}).json()["error"]
    assert error["field"] == "path.waypoints.1" and error["value"] == path["waypoints"][1]
    assert error["limit"].startswith("different from path.waypoints.0")
