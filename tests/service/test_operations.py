"""Operations: request ids, metrics, readiness, API keys, CORS, body size, time budgets."""

import re
import time

import anyio
import pytest
from fastapi.testclient import TestClient

from planning.errors import BudgetExceeded
from service.app import create_app
from service.execution import Executor
from service.metrics import Metrics
from service.settings import Settings
from service.worker import warm_between_tasks
from tests.service import workload

JOINT = {"kind": "joint", "waypoints": [[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491]]}


def app_with(**changes):
    return create_app(Settings.from_environment(warm_up=False, spare_workers=0, **changes))


def test_request_id_is_echoed_or_made(client):
    assert client.get("/healthz", headers={"X-Request-ID": "abc-123"}).headers["x-request-id"] \
        == "abc-123"
    made = client.get("/healthz").headers["x-request-id"]
    assert len(made) == 32


def test_readiness_and_metrics(client):
    deadline = time.monotonic() + 120
    while client.get("/readyz").status_code != 200 and time.monotonic() < deadline:
        time.sleep(0.5)          # the worker process is still building its solvers
    ready = client.get("/readyz").json()
    assert ready["status"] == "ready" and "boreks2201" in ready["models"]
    assert "toppra" in ready["methods"] and ready["worker_processes"] >= 1
    client.post("/plan", json={"path": JOINT})
    client.post("/plan", json={"path": JOINT, "duration": 0.01})
    text = client.get("/metrics").text
    assert 'backhoe_requests_total{endpoint="/plan",method="POST",status="200"}' in text
    assert 'backhoe_requests_total{endpoint="/plan",method="POST",status="422"}' in text
    assert 'backhoe_planning_failures_total{error="Infeasible",method="quintic",operation="plan"}' \
        in text
    assert "backhoe_request_seconds_bucket" in text


def test_api_key_guards_everything_but_health():
    # a budget above the worker processes' start on a loaded machine: keys are under test
    with TestClient(app_with(api_key="s3cret", plan_budget_s=120)) as guarded:
        assert guarded.get("/healthz").status_code == 200
        for method, url in (("GET", "/machines"), ("GET", "/metrics"), ("GET", "/scenarios"),
                            ("POST", "/plan")):
            response = guarded.request(method, url, json={"path": JOINT})
            assert response.status_code == 401, url
            assert response.json()["error"]["code"] == "unauthorized"
        wrong = guarded.post("/plan", json={"path": JOINT}, headers={"X-API-Key": "nope"})
        assert wrong.status_code == 401
        right = guarded.post("/plan", json={"path": JOINT}, headers={"X-API-Key": "s3cret"})
        assert right.status_code == 200


def test_cors_is_closed_by_default_and_opens_by_setting(client):
    preflight = {"Origin": "https://example.org", "Access-Control-Request-Method": "POST"}
    closed = client.options("/plan", headers=preflight)
    assert "access-control-allow-origin" not in closed.headers
    with TestClient(app_with(cors_origins=("https://example.org",))) as opened:
        response = opened.options("/plan", headers=preflight)
        assert response.headers["access-control-allow-origin"] == "https://example.org"


def test_bodies_over_the_limit_are_refused():
    with TestClient(app_with(max_body_bytes=1000)) as small:
        big = {"path": {"kind": "joint", "waypoints": [[0.0, -1.5, -1.0]] * 200}}
        response = small.post("/plan", json=big)
        assert response.status_code == 413
        assert response.json()["error"]["code"] == "body_too_large"

        def chunks():
            yield b'{"path": {"kind": "joint", "waypoints": ['
            for _ in range(200):
                yield b"[0.0, -1.5, -1.0],"
            yield b"[0.1, -1.5, -1.0]]}}"

        streamed = small.post("/plan", content=chunks(),
                              headers={"content-type": "application/json"})
        assert streamed.status_code == 413


@pytest.mark.parametrize("fast", [True, False])
def test_work_past_its_budget_is_a_503_and_its_worker_is_replaced(fast):
    """In either lane, work still running 0.5 s past its 1 s budget is answered BudgetExceeded
    then, and the worker process running it is killed and replaced."""
    executor = Executor(2, Metrics())
    executor.start(None)
    pool = executor.fast_pool if fast else executor.pool
    try:
        deadline = time.monotonic() + 120
        while not executor.status()["ready"]:
            assert time.monotonic() < deadline
            time.sleep(0.1)

        async def main():
            worker = await executor.run_in_process("plan", "pid", 5.0, workload.pid, fast=fast)
            started = time.perf_counter()
            with pytest.raises(BudgetExceeded) as info:     # "large_body": the label of a
                await executor.run_in_process("plan", "large_body", 1.0, workload.overrun,
                                              fast=fast)   # body too large to read in the loop
            return worker, time.perf_counter() - started, info.value

        worker, elapsed, error = anyio.run(main)
        assert 1.0 <= elapsed < 1.5 + 0.25
        # the error names the budget it overran, not the internal label
        assert (error.field, error.limit) == ("budget_s", 1.0) and 1.0 <= error.value < elapsed
        assert worker not in {w.process.pid for w in pool._workers}
        assert not any(w.process.pid == worker and w.alive() for w in pool._workers)
    finally:
        executor.close()


def test_a_spare_takes_a_killed_workers_place_at_once():
    """One request that overruns its budget must not take its lane down for a worker's start
    (seconds; a minute on a loaded machine): the spare serves the next request at once."""
    executor = Executor(2, Metrics(), spares=1)
    executor.start(None)
    pool = executor.pool
    try:
        deadline = time.monotonic() + 120
        while not (executor.status()["ready"] and pool._standby):
            assert time.monotonic() < deadline
            time.sleep(0.05)
        spare = pool._standby[0].process.pid

        async def main():
            with pytest.raises(BudgetExceeded):
                await executor.run_in_process("plan", "slow", 1.0, workload.overrun)
            started = time.perf_counter()
            pid = await executor.run_in_process("plan", "pid", 5.0, workload.pid)
            return pid, time.perf_counter() - started

        pid, waited = anyio.run(main)
        assert pid == spare and waited < 0.5, (pid, spare, waited)
        deadline = time.monotonic() + 120
        while not pool._standby:                # and a new spare starts behind it
            assert time.monotonic() < deadline
            time.sleep(0.05)
        assert pool._standby[0].process.pid not in (pid, spare)
    finally:
        executor.close()


def _ready_executor(spares: int, warm, within_s: float = 120.0) -> Executor:
    """A two-lane executor started with ``warm``, once every worker is up with its libraries
    loaded (closed if that takes more than ``within_s``)."""
    executor = Executor(2, Metrics(), spares=spares)
    executor.start(warm)
    deadline = time.monotonic() + within_s
    try:
        while not executor.status()["ready"]:
            assert time.monotonic() < deadline
            time.sleep(0.05)
    except BaseException:
        executor.close()
        raise
    return executor


def test_a_fresh_worker_serves_between_its_warm_up_steps():
    """A replaced worker must not hold its lane for its whole warm-up (the real one takes 12 s on
    a quiet machine, minutes on a loaded one): it serves a request after one step at most, and
    warms on while idle."""
    steps = 60                                   # 15 s of warm-up, 0.25 s a step
    executor = _ready_executor(0, (warm_between_tasks, (workload.slow_warm_up, steps)))
    try:
        async def main():
            started = time.perf_counter()
            first = await executor.run_in_process("plan", "progress", 5.0,
                                                  workload.warm_up_progress)
            waited = time.perf_counter() - started
            await anyio.sleep(1.0)
            later = await executor.run_in_process("plan", "progress", 5.0,
                                                  workload.warm_up_progress)
            return first, waited, later

        first, waited, later = anyio.run(main)
        assert first < steps and waited < 1.0 + workload.STEP_S, (first, waited)
        assert later > first          # it went on warming while idle
    finally:
        executor.close()


def test_a_request_at_a_fresh_lane_never_waits_behind_a_warm_up_step():
    """With a spare, the serving worker starts cold and the spare warms: the first request is
    answered at once (a warm-up step here takes 1 s), and once the spare has warmed the two
    change places, so later requests meet a warm worker and the cold one warms as the spare."""
    steps = 4                                   # 4 s of warm-up, 1 s a step
    executor = _ready_executor(1, (warm_between_tasks, (workload.slow_warm_up, steps, 1.0)))
    pool = executor.pool
    try:
        async def progress():
            started = time.perf_counter()
            done = await executor.run_in_process("plan", "progress", 5.0,
                                                  workload.warm_up_progress)
            return done, time.perf_counter() - started

        waits = []
        for _ in range(5):                  # while the spare warms: never behind a step
            done, waited = anyio.run(progress)
            assert done == 0, done          # the serving worker runs no step
            waits.append(waited)
            time.sleep(0.2)
        assert max(waits) < 0.9, waits
        deadline = time.monotonic() + 180
        while anyio.run(progress)[0] != steps:      # the warm spare has taken its place
            assert time.monotonic() < deadline
            time.sleep(0.2)
        deadline = time.monotonic() + 60
        while not pool._standby:            # and the cold one stands by, warming
            assert time.monotonic() < deadline
            time.sleep(0.1)
        assert not pool._cold
    finally:
        executor.close()


def test_a_worker_that_died_idle_is_replaced_without_a_503():
    body = {"scenario": "paper-digging", "method": "toppra", "sample_time": 0.05}
    with TestClient(app_with()) as client:
        deadline = time.monotonic() + 120   # started (slowly on a loaded machine)
        while client.get("/readyz").status_code != 200 and time.monotonic() < deadline:
            time.sleep(0.2)
        assert client.post("/plan", json=body).status_code == 200
        pool = client.app.state.executor.pool
        for worker in list(pool._workers):
            worker.process.kill()
        time.sleep(0.5)
        deadline = time.monotonic() + 120   # the monitor replaces it (slowly on a loaded machine)
        while client.get("/readyz").status_code != 200 and time.monotonic() < deadline:
            time.sleep(0.2)
        assert client.post("/plan", json=body).status_code == 200
        assert pool.status()["alive"] == pool.size


def test_settings_read_every_documented_variable(monkeypatch):
    monkeypatch.setenv("BACKHOE_WARM_UP", "0")
    monkeypatch.setenv("BACKHOE_LOG_LEVEL", "warning")
    monkeypatch.setenv("BACKHOE_PLAN_BUDGET_S", "2.5")
    settings = Settings.from_environment()
    assert (settings.warm_up, settings.log_level, settings.plan_budget_s) == (False, "warning", 2.5)
    monkeypatch.setenv("BACKHOE_WARM_UP", "On")
    assert Settings.from_environment().warm_up is True
    monkeypatch.setenv("BACKHOE_WARM_UP", "maybe")
    with pytest.raises(ValueError, match="BACKHOE_WARM_UP"):
        Settings.from_environment()
    # Every variable the modules document (the answers' settings and the service's own) is a
    # setting, and every setting is documented.
    import application.settings
    import service.settings
    documented = set(re.findall(r"``(BACKHOE_[A-Z_]+)``",
                                application.settings.__doc__ + service.settings.__doc__))
    assert documented == {f"BACKHOE_{name.upper()}" for name in Settings.model_fields}


def test_simulations_answer_at_most_max_samples():
    body = {"plan": {"scenario": "paper-digging", "sample_time": 0.01}, "hold_time": 0.5,
            "controller": {"kind": "none", "sample_time": 0.01}}
    with TestClient(app_with()) as client:
        samples = len(client.post("/simulate", json=body).json()["t"])
    with TestClient(app_with(max_samples=samples)) as client:
        assert client.post("/simulate", json=body).status_code == 200
    with TestClient(app_with(max_samples=samples - 1)) as client:
        answer = client.post("/simulate", json=body)
    error = answer.json()["error"]
    assert answer.status_code == 422 and error["field"] == "controller.sample_time"
    assert error["value"] == 0.01 and 0.01 < error["limit"] < 0.0102
    assert str(samples) in error["message"]


@pytest.mark.parametrize("variable, value", [("BACKHOE_LOG_LEVEL", "verbose"),
                                             ("BACKHOE_MAX_SAMPLES", "abc"),
                                             ("BACKHOE_MAX_SAMPLES", "1")])
def test_bad_settings_are_named_at_start_up(monkeypatch, variable, value):
    monkeypatch.setenv(variable, value)
    with pytest.raises(ValueError, match=variable):
        Settings.from_environment()


def _server_timing(response) -> dict:
    parts = (part.strip().partition(";dur=") for part in
             response.headers["server-timing"].split(","))
    return {name: float(duration) / 1e3 for name, _, duration in parts}


def test_answers_say_where_their_time_went(client):
    """``Server-Timing``: the server's total from arrival to answer, and the time the worker
    process spent on it, each within what the client saw."""
    started = time.perf_counter()
    answer = client.post("/plan", json={"path": JOINT, "sample_time": 0.01})
    seen = time.perf_counter() - started
    timing = _server_timing(answer)
    assert answer.status_code == 200 and set(timing) == {"total", "work"}
    assert 0.0 < timing["work"] < timing["total"] < seen
    refused = client.post("/plan", json={"path": JOINT, "duration": 0.01})   # in a worker too
    assert refused.status_code == 422 and 0.0 < _server_timing(refused)["work"]
    health = _server_timing(client.get("/healthz"))
    assert set(health) == {"total"} and health["total"] > 0.0


def test_the_service_does_not_load_the_toppra_library():
    """toppra is the test and benchmark reference of TOPP-RA's passes, not the service's: a
    worker's libraries, the app and a plan by every closed-form method (TOPP-RA included) leave
    it unimported (a fresh interpreter, so no other test's import counts)."""
    import subprocess
    import sys

    script = ("import sys\n"
              "from service.worker import load_libraries\n"
              "load_libraries()\n"
              "from service.app import create_app\n"
              "from service.settings import Settings\n"
              "create_app(Settings.from_environment(warm_up=False))\n"
              "from planning.machine.catalog import MachineCatalog\n"
              "from planning.planners import plan\n"
              "from planning.planners.problem import JointPath, PlanProblem, RodLimits\n"
              "machine = MachineCatalog().get('boreks2201')\n"
              "import numpy as np\n"
              "path = JointPath(np.array([[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491]]))\n"
              "for method in ('toppra', 'lspb', 'quintic'):\n"
              "    plan(PlanProblem(machine, path, RodLimits.of(machine)), method)\n"
              "print('toppra' in sys.modules)\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=300)
    assert done.stdout.strip() == "False", done.stderr[-2000:]
