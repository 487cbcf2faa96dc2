"""/plan with a load: forces in every answer, the dynamic limits on by default and off on request,
and /simulate planning for its own payload and soil."""

import numpy as np
import pytest

from application.schemas.plan import PlanResponse

METHODS = ["quintic", "lspb", "toppra", "min_jerk"]


def _plan(client, **body):
    response = client.post("/plan", json={"scenario": "paper-digging", **body})
    assert response.status_code == 200, response.text
    answer = response.json()
    PlanResponse.model_validate(answer)
    return answer


@pytest.mark.parametrize("method", METHODS)
def test_every_plan_states_its_forces_and_their_ratios(client, method):
    answer = _plan(client, method=method, load={"payload": 450})
    for name, series in answer["cylinders"].items():
        force = np.array(series["force"])
        assert force.shape == np.array(series["velocity"]).shape
        summary = answer["summary"]["cylinders"][name]
        assert summary["peak_force"] >= np.abs(force).max() * (1 - 1e-12)
        ratio = np.where(force >= 0, force / summary["max_extend_force"],
                         -force / summary["max_retract_force"]).max()
        assert ratio <= summary["peak_force_ratio"] * (1 + 1e-12) <= 0.9 * (1 + 1e-4)
        assert 0 < summary["peak_valve_ratio"] <= 0.9 * (1 + 1e-4)


def test_dynamics_on_by_default_off_on_request(client):
    on = _plan(client, method="toppra", load={"payload": 450})
    off = _plan(client, method="toppra", load={"payload": 450}, limits={"dynamics": False})
    assert on["summary"]["duration"] > off["summary"]["duration"]
    # null: the open valve cannot move that rod at all somewhere (unbounded)
    assert any(c["peak_valve_ratio"] is None or c["peak_valve_ratio"] > 0.9
               for c in off["summary"]["cylinders"].values())
    empty = _plan(client, method="toppra")
    assert empty["summary"]["duration"] != on["summary"]["duration"]


def test_simulate_plans_for_its_payload_unless_the_plan_states_a_load(client):
    def simulated(**body):
        response = client.post("/simulate", json={"plan": {"scenario": "paper-digging",
                                                           "method": "toppra", **body},
                                                  "payload": 450})
        assert response.status_code == 200, response.text
        return response.json()

    planned_for_it = simulated()
    unaware = simulated(load={"payload": 0})
    assert planned_for_it["t"][-1] > unaware["t"][-1]
    assert _plan(client, method="toppra", load={"payload": 450})["summary"]["duration"] == \
        pytest.approx(planned_for_it["t"][-1], abs=5e-3)
