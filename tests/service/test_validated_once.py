"""A request is validated once, scenario included, on its way to the planner: the route
validates it (filling in the scenario's fields), and a worker process gets that validated
request as it is."""

import pickle

import pytest

import application.schemas.plan as plan_schema
from application.schemas.plan import PlanRequest
from application.schemas.simulate import SimulateRequest

BODY = {"scenario": "paper-digging", "method": "lspb", "sample_time": 0.05}


@pytest.fixture
def lookups(monkeypatch):
    """The scenario names looked up while validating (once per validation of a body)."""
    seen = []
    real = plan_schema.scenario_request
    monkeypatch.setattr(plan_schema, "scenario_request",
                        lambda name: seen.append(name) or real(name))
    return seen


def test_the_route_validates_a_scenario_request_once(client, lookups):
    answer = client.post("/plan", json=BODY)
    assert answer.status_code == 200, answer.text
    assert lookups == ["paper-digging"]
    assert answer.json()["summary"]["scenario"] == "paper-digging"


def test_the_route_validates_a_simulation_request_once(client, lookups):
    answer = client.post("/simulate", json={"plan": BODY})
    assert answer.status_code == 200, answer.text
    assert lookups == ["paper-digging"]      # the plan's scenario, filled in once
    assert answer.json()["summary"]["simulated_time"] > 1.0     # the digging plan was run


def test_a_simulation_request_validates_its_plan_once(lookups):
    request = SimulateRequest.model_validate({"plan": BODY})
    assert lookups == ["paper-digging"] and request.plan.path.kind == "digging"


def test_the_worker_gets_the_validated_request_unchanged(lookups):
    request = PlanRequest.model_validate(BODY)
    crossed = pickle.loads(pickle.dumps(request))      # as it crosses to a worker process
    assert lookups == ["paper-digging"]
    assert crossed == request and crossed.model_fields_set == request.model_fields_set


def test_given_fields_win_and_null_keeps_the_scenarios(lookups):
    request = PlanRequest.model_validate({**BODY, "duration": 9.0, "path": None})
    assert request.duration == 9.0 and request.path.kind == "digging"


def test_unknown_and_malformed_scenarios(client):
    unknown = client.post("/plan", json={"scenario": "nope"})
    assert unknown.status_code == 404 and unknown.json()["error"]["field"] == "scenario"
    malformed = client.post("/plan", json={"scenario": ["paper-digging"]})
    assert malformed.status_code == 422 and malformed.json()["error"]["field"] == "scenario"
