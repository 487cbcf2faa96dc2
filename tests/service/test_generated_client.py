"""A Python client generated from the committed spec, against the real server on loopback."""

import importlib
import subprocess
import sys

import pytest

from openapi.generate import TARGET
from tests.live_server import live_server


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    out = tmp_path_factory.mktemp("client")
    config = out / "config.yaml"
    config.write_text("post_hooks: []\n")
    subprocess.run([sys.executable, "-m", "openapi_python_client", "generate", "--path",
                    str(TARGET), "--meta", "none", "--config", str(config), "--output-path",
                    str(out / "backhoe_client")], check=True, capture_output=True, cwd=out)
    sys.path.insert(0, str(out))
    try:
        yield importlib.import_module("backhoe_client")
    finally:
        sys.path.remove(str(out))


@pytest.fixture(scope="module")
def server():
    with live_server("/readyz") as url:   # ready: worker processes up, solvers built
        yield url


def test_generated_client_plans_through_the_real_server(generated, server):
    from backhoe_client.api.planning import list_scenarios, plan_trajectory
    from backhoe_client.models import ErrorResponse, PlanRequest, PlanResponse

    client = generated.Client(base_url=server, timeout=30)
    scenarios = list_scenarios.sync(client=client)
    assert {s.name for s in scenarios} >= {"paper-digging", "paper-levelling"}

    request = PlanRequest.from_dict({"scenario": "paper-levelling", "method": "lspb",
                                     "sample_time": 0.01})
    answer = plan_trajectory.sync(client=client, body=request)
    assert isinstance(answer, PlanResponse)
    assert answer.summary.method == "lspb" and answer.summary.max_path_error < 1e-8
    assert answer.t[0] == 0 and answer.t[-1] == pytest.approx(answer.summary.duration)
    assert len(answer.joints.boom.angle) == answer.summary.sample_count
    assert max(abs(v) for v in answer.cylinders.stick.velocity) <= 0.5

    too_short = PlanRequest.from_dict({"scenario": "paper-levelling", "duration": 0.1})
    error = plan_trajectory.sync(client=client, body=too_short)
    assert isinstance(error, ErrorResponse)
    assert error.error.code == "infeasible" and error.error.field == "duration"


def test_generated_client_simulates_through_the_real_server(generated, server):
    from backhoe_client.api.simulation import simulate_plan
    from backhoe_client.models import SimulateRequest, SimulateResponse

    client = generated.Client(base_url=server, timeout=60)
    request = SimulateRequest.from_dict({"plan": {"scenario": "paper-digging"},
                                         "controller": {"kind": "pid"}})
    answer = simulate_plan.sync(client=client, body=request)
    assert isinstance(answer, SimulateResponse)
    assert len(answer.t) == len(answer.joints.boom.actual) == len(answer.tip.actual_x)
    assert answer.summary.cylinders.stick.max_abs_error < 0.005
    assert answer.summary.real_time_factor > 1
