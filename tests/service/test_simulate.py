"""``POST /simulate`` through the API: contract, oracles and bad input."""

import numpy as np
import pytest

from application.schemas.simulate import SimulateResponse
from tests import oracles

DIGGING = {"plan": {"scenario": "paper-digging"}}


def simulate(client, **body):
    response = client.post("/simulate", json={**DIGGING, **body})
    assert response.status_code == 200, response.text
    answer = response.json()
    SimulateResponse.model_validate(answer)
    return answer


def worst_rod_error(answer):
    return max(v["max_abs_error"] for v in answer["summary"]["cylinders"].values())


def test_simulated_tip_is_the_forward_kinematics_of_the_simulated_joints(client, machine):
    answer = simulate(client)
    q = np.column_stack([answer["joints"][n]["actual"] for n in ("boom", "stick", "bucket")])
    tip = oracles.world_pins(machine, q)["tip"]
    assert np.abs(tip[:, 0] - answer["tip"]["actual_x"]).max() < 1e-9
    assert np.abs(tip[:, 1] - answer["tip"]["actual_y"]).max() < 1e-9
    error = np.array(answer["tip"]["desired_x"]) - np.array(answer["tip"]["actual_x"])
    assert np.abs(error - answer["tip"]["error_x"]).max() < 1e-12
    assert answer["summary"]["tip_max_abs_error_x"] == pytest.approx(np.abs(error).max())
    for name, cylinder in answer["cylinders"].items():
        difference = np.array(cylinder["desired"]) - np.array(cylinder["actual"])
        assert np.abs(difference - cylinder["error"]).max() < 1e-12
        assert answer["summary"]["cylinders"][name]["max_abs_error"] == pytest.approx(
            np.abs(difference).max())


@pytest.mark.parametrize("scenario", ["paper-digging", "paper-levelling"])
def test_pid_at_least_halves_the_peak_rod_error_of_feedforward(client, scenario):
    """On masses 20 % over the controller's nominal model (on the nominal machine the
    feedforward alone tracks to a few hundredths of a millimetre: nothing for the PID)."""
    plan = {"plan": {"scenario": scenario}, "model_error": 1.2}
    pid = worst_rod_error(simulate(client, **plan))
    feedforward = worst_rod_error(simulate(client, **plan, controller={"kind": "none"}))
    assert pid <= 0.5 * feedforward


def test_loads_the_plan_does_not_know_make_tracking_worse(client):
    unaware = {"plan": {"scenario": "paper-digging", "load": {"payload": 0}}}
    pid = worst_rod_error(simulate(client, **unaware))
    loaded = worst_rod_error(simulate(client, **unaware, payload=450))
    digging = worst_rod_error(simulate(client, **unaware, soil={"category": "II"}))
    assert loaded > pid and digging > pid


def test_the_plan_plans_for_the_simulated_load_unless_it_states_its_own(client):
    response = client.post("/simulate", json={**DIGGING, "soil": {"category": "II"}})
    assert response.status_code == 422
    error = response.json()["error"]
    assert error["field"] == "load" and "boom cylinder" in error["message"]
    assert error["value"] > error["limit"]
    depth = next(d for d in error["details"] if d["field"] == "path.depth")["value"]
    assert 0 < depth < 0.5


def test_the_feedforward_knows_the_planned_load(client):
    """Soil I and 200 kg, planned for (the plan's load defaults to the simulation's): the tooth
    within 10 mm, no valve saturated; the same simulation whose plan states an empty bucket and
    no soil (the controller plans for that) misses by over five times as much."""
    body = {"payload": 200, "soil": {"category": "I"}}
    known = simulate(client, **body)["summary"]
    unknown = simulate(client, **body, plan={"scenario": "paper-digging",
                                             "load": {"payload": 0}})["summary"]
    assert known["tip_max_abs_error_x"] <= 0.01 and known["tip_max_abs_error_y"] <= 0.01
    assert not known["saturated"]
    worst = max(known["tip_max_abs_error_x"], known["tip_max_abs_error_y"])
    assert max(unknown["tip_max_abs_error_x"], unknown["tip_max_abs_error_y"]) > 5 * worst


def test_the_pump_supply_is_used(client):
    constant = simulate(client)["summary"]
    pump = simulate(client, supply="pump")["summary"]
    assert pump["tip_max_abs_error_x"] != constant["tip_max_abs_error_x"]


def test_gain_sets_and_overrides_are_used(client):
    table1 = simulate(client, controller={"kind": "pid", "gains": "paper_table1"})
    assert table1["summary"]["controller"].endswith("paper_table1")
    tuned = simulate(client, controller={"kind": "pid", "boom": {"kp": 3.0}})
    assert "overrides" in tuned["summary"]["controller"]
    force = simulate(client, actuator="force", controller={"kind": "none"})
    assert force["summary"]["actuator"] == "force"
    compensated = simulate(client, controller={"kind": "pid", "load_compensation": True})
    assert compensated["summary"]["controller"] == "pid:tuned+load_compensation"
    assert compensated["cylinders"]["boom"]["command"] != simulate(client)["cylinders"]["boom"][
        "command"]


@pytest.mark.parametrize("body, status, field", [
    ({"controller": {"kind": "pid", "gains": "mine"}}, 422, "controller.gains"),
    ({"controller": {"kind": "lqr"}}, 422, "controller.kind"),
    ({"soil": {}}, 422, "soil"),
    ({"soil": {"category": "V"}}, 422, "soil.category"),
    ({"payload": -1}, 422, "payload"),
    ({"plant_step": 0.01}, 422, "plant_step"),
    ({"supply": "accumulator"}, 422, "supply"),
    ({"actuator": "force", "controller": {"kind": "pid", "load_compensation": True}}, 422,
     "controller.load_compensation"),
    ({"controller": {"kind": "pid", "boom": {"n": 500.0}}}, 422, "controller.boom.n"),
    ({"plan": {"scenario": "paper-digging", "duration": 0.2}}, 422, "duration"),
    ({"plan": {"scenario": "nope"}}, 404, "scenario"),
])
def test_bad_simulations_name_the_field(client, body, status, field):
    response = client.post("/simulate", json={**DIGGING, **body})
    assert response.status_code == status, response.text
    assert response.json()["error"]["field"] == field


@pytest.mark.parametrize("scenario", ["paper-levelling", "paper-digging"])
def test_a_plan_within_the_machines_pump_flow_holds_on_the_pump_supply(client, scenario):
    """TOPP-RA with ``use_machine_pump_flow`` and a full bucket, run on the flow-limited pump
    supply: within 10 mm at the tip in x and y (the goal with the planned load simulated), as
    on the constant supply. The plan draws at most the delivery less the circuit's leaks, here
    from the machine file's own figures (both metering edges and the piston seal of each of
    the three cylinders at the supply's pressure drop to tank); planned to the whole delivery,
    the leaks sank the supply pressure and the tip missed by 35 / 70 mm on levelling."""
    import tomllib
    from pathlib import Path

    import planning

    with open(Path(planning.__file__).parent / "models" / "boreks2201.toml", "rb") as handle:
        h = tomllib.load(handle)["hydraulics"]
    leaks = 3 * (2 * h["valve_leakage_m3pspa"] + h["cylinder_leakage_m3pspa"]) * (
        h["relief_pressure_pa"] - h["tank_pressure_pa"])
    plan = {"scenario": scenario, "method": "toppra", "limits": {"use_machine_pump_flow": True}}
    planned = client.post("/plan", json={**plan, "load": {"payload": 450}}).json()["summary"]
    assert planned["max_pump_flow"] == pytest.approx(h["pump_flow_m3ps"] - leaks, rel=1e-12)
    assert planned["peak_pump_flow"] <= planned["max_pump_flow"] * (1 + 1e-9)
    summary = simulate(client, plan=plan, payload=450, supply="pump")["summary"]
    assert not summary["saturated"]
    assert summary["tip_max_abs_error_x"] <= 0.010 and summary["tip_max_abs_error_y"] <= 0.010
