"""Hostile and heavy traffic (issue 11): budgets that bound the work, bodies counted in bytes,
no 500s, bounded metrics, CORS with a key, worker life, load shedding, strict input."""

import json
import os
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import anyio
import numpy as np
import pytest
from fastapi.testclient import TestClient

from planning.optimisation import solver
from service.app import create_app
from service.settings import Settings

ROOT = Path(__file__).resolve().parents[2]
JOINT = {"kind": "joint", "waypoints": [[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491]]}
JSON = {"content-type": "application/json"}


def app_with(**changes):
    return create_app(Settings.from_environment(warm_up=False, log_level="warning", spare_workers=0,
                                               **changes))


def random_waypoints(count: int, seed: int = 0) -> list:
    """Joint waypoints inside the ranges of the Boreks 2201 (rad)."""
    rng = np.random.default_rng(seed)
    low, high = np.array([-0.3, -2.2, -1.8]), np.array([0.6, -1.0, 0.0])
    return (low + (high - low) * rng.random((count, 3))).round(4).tolist()


def wait_ready(client, seconds: float = 120.0) -> None:
    deadline = time.monotonic() + seconds
    while client.get("/readyz").status_code != 200:
        assert time.monotonic() < deadline, client.get("/readyz").json()
        time.sleep(0.2)


# -- budgets bound the work ----------------------------------------------------------------------

def test_an_overrunning_plan_ends_and_stops_computing_within_budget_plus_one_second():
    """LSPB through 1,000 waypoints takes seconds; with a 1 s budget the answer is a 503 by
    budget + 1 s, and no thread of this process keeps computing it afterwards."""
    body = {"path": {"kind": "joint", "waypoints": random_waypoints(1000)}, "method": "lspb",
            "sample_time": 0.1}
    with TestClient(app_with(plan_budget_s=1.0)) as client:
        wait_ready(client)
        started = time.perf_counter()
        answer = client.post("/plan", json=body)
        elapsed = time.perf_counter() - started
        assert answer.status_code == 503 and answer.json()["error"]["code"] == "budget_exceeded"
        assert elapsed < 1.0 + 1.0, elapsed
        error = answer.json()["error"]     # the request's budget, and the time spent on it
        assert error["field"] == "budget_s" and error["limit"] == 1.0
        assert 1.0 <= error["value"] <= elapsed
        cpu = time.process_time()
        time.sleep(1.5)
        assert time.process_time() - cpu < 0.3     # the work is not going on in this process


def test_an_overrunning_min_jerk_frees_its_worker_within_budget_plus_one_second():
    """A new min_jerk structure (8 waypoints: a build of seconds) with a 1 s budget: the answer
    comes by budget + 1 s and the worker that ran it is gone, replaced by a live one."""
    body = {"path": {"kind": "joint", "waypoints": random_waypoints(8, seed=3)},
            "method": "min_jerk"}
    with TestClient(app_with(plan_budget_s=1.0)) as client:
        wait_ready(client)
        pool = client.app.state.executor.pool
        before = {worker.process.pid: worker for worker in pool._workers}
        started = time.perf_counter()
        answer = client.post("/plan", json=body)
        assert time.perf_counter() - started < 2.0
        if answer.status_code == 503:   # it did overrun (a fast machine may build in time)
            assert answer.json()["error"]["code"] == "budget_exceeded"
            deadline = time.monotonic() + 1.0   # killed by the pool's renewal thread
            while not all(w.process.poll() is not None for w in before.values()):
                assert time.monotonic() < deadline, "the overrunning worker is still alive"
                time.sleep(0.02)
            wait_ready(client)
            assert set(w.process.pid for w in pool._workers).isdisjoint(before)
        else:
            assert answer.status_code in (200, 422), answer.text


def test_min_jerk_structures_are_capped_by_waypoint_count(client):
    wait_ready(client)
    answer = client.post("/plan", json={"path": {"kind": "joint",
                                                 "waypoints": random_waypoints(9)},
                                        "method": "min_jerk"})
    error = answer.json()["error"]
    assert answer.status_code == 422 and error["field"] == "path.waypoints"
    assert error["limit"] == 8 and error["value"] == 9


class _Sized:
    def __init__(self, size: int) -> None:
        self.size, self.build_time = size, 0.0


def test_the_solver_cache_is_bounded_in_size_units():
    cache = solver.SolverCache(size=100, units=1000)
    for key in range(20):
        with cache.pool(key, lambda: _Sized(300)).checkout():
            pass
        assert cache.units <= 1000
    assert cache.units == 900        # three structures of 300 units fit


# -- bodies --------------------------------------------------------------------------------------

async def _asgi(app, method: str, path: str, headers: list, chunks: list,
                complete: bool = True, pause_s: float = 0.0, received: list | None = None):
    """Drive ``app`` directly with a body sent in ``chunks`` (as a server would pass it),
    ``pause_s`` apart; each chunk handed over is appended to ``received``."""
    scope = {"type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1",
             "method": method, "path": path, "raw_path": path.encode(), "query_string": b"",
             "root_path": "", "scheme": "http", "server": ("test", 80),
             "client": ("test", 1), "headers": [(k.encode(), v.encode()) for k, v in headers]}
    queue = list(chunks)
    received = [] if received is None else received
    answer = {"status": None, "headers": {}, "body": b""}

    async def receive():
        if not queue:
            await anyio.sleep(3600)       # a client that never sends the rest
        if received:
            await anyio.sleep(pause_s)
        chunk = queue.pop(0)
        received.append(chunk)
        return {"type": "http.request", "body": chunk, "more_body": bool(queue) or not complete}

    async def send(message):
        if message["type"] == "http.response.start":
            answer["status"] = message["status"]
            answer["headers"] = {k.decode(): v.decode() for k, v in message["headers"]}
        elif message["type"] == "http.response.body":
            answer["body"] += message.get("body", b"")

    await app(scope, receive, send)
    return answer


def test_the_body_limit_counts_bytes_received_whatever_content_length_says():
    """Content-Length: 5 with a chunked body of 20 kB on a 1,000-byte limit: a 413."""
    app = app_with(max_body_bytes=1000)
    body = json.dumps({"path": {"kind": "joint", "waypoints": [[0.0, -1.5, -1.0]] * 1000}})
    chunks = [body[i:i + 500].encode() for i in range(0, len(body), 500)]
    headers = [("content-type", "application/json"), ("content-length", "5"),
               ("transfer-encoding", "chunked")]

    async def main():
        with anyio.fail_after(10):
            return await _asgi(app, "POST", "/plan", headers, chunks)

    answer = anyio.run(main)
    assert answer["status"] == 413, answer
    assert json.loads(answer["body"])["error"]["code"] == "body_too_large"


def test_a_body_left_unfinished_is_answered_408_after_the_read_timeout():
    app = app_with(read_timeout_s=0.5)

    async def main():
        with anyio.fail_after(10):
            return await _asgi(app, "POST", "/plan", [("content-type", "application/json")],
                               [b'{"path": '], complete=False)

    started = time.perf_counter()
    answer = anyio.run(main)
    assert answer["status"] == 408 and time.perf_counter() - started < 2.0


LARGE = [
    ("/plan", {"path": {"kind": "joint", "waypoints": [[0.0, -1.0, -1.0]] * 3000}}),  # too many
    ("/plan", {"path": JOINT, "unknown": [0.0] * 100_000}),
    ("/simulate", {"plan": {"scenario": "paper-digging"}, "payload": "450",
                   "padding": "x" * 40_000}),
    ("/kinematics", {"joints": {"boom": [0.1] * 4000, "stick": [-1.5] * 4000,
                                "bucket": [-1.0] * 4000}}),                  # valid: a 200
    ("/kinematics", {"joints": {"boom": [0.1] * 4000, "stick": [-1.5] * 4000,
                                "bucket": [True] * 4000}}),
]


@pytest.mark.parametrize("url, body", LARGE)
def test_large_bodies_are_validated_in_a_worker_process_with_the_same_answer(
        client, monkeypatch, url, body):
    """A body over LARGE_BODY_BYTES is never parsed in the web process; its answer is the one
    the web process gives when it parses the body itself (threshold raised)."""
    from service import body as module

    calls = []
    original = module.validated
    monkeypatch.setattr(module, "validated", lambda *args: calls.append(1) or original(*args))
    data = json.dumps(body).encode()
    assert len(data) > module.LARGE_BODY_BYTES
    off_loop = client.post(url, content=data, headers=JSON)
    assert calls == []
    monkeypatch.setattr(module, "LARGE_BODY_BYTES", 10 ** 9)
    in_process = client.post(url, content=data, headers=JSON)
    assert calls == [1]
    assert off_loop.status_code == in_process.status_code
    assert off_loop.status_code == (200 if "stick" in body.get("joints", {}) and
                                    body["joints"]["bucket"][0] is not True else 422)
    assert off_loop.content == in_process.content
    assert off_loop.headers["content-type"] == in_process.headers["content-type"]


def test_an_unreadable_large_body_is_the_same_422_as_a_small_one(client):
    from service.body import LARGE_BODY_BYTES

    small = client.post("/plan", content=b'{"scenario": nope}', headers=JSON)
    large = client.post("/plan", content=b'{"scenario": ' + b" " * LARGE_BODY_BYTES + b'nope}',
                        headers=JSON)
    assert small.status_code == large.status_code == 422
    assert small.json()["error"]["field"] == large.json()["error"]["field"] == "body"
    assert large.json()["error"]["message"].startswith("the body is not readable JSON")


def test_echoes_are_capped(client):
    answer = client.post("/plan", json={"path": {"kind": "joint",
                                                 "waypoints": [[0.0, -1.0, -1.0]] * 100_000}})
    assert answer.status_code == 422 and len(answer.content) < 5_000
    error = answer.json()["error"]
    assert error["field"] == "path.waypoints" and len(json.dumps(error["value"])) <= 210
    unknown = client.post("/plan", json={"path": JOINT, "x" * 10_000: [1.0] * 100_000})
    assert unknown.status_code == 422 and len(unknown.content) < 5_000


@pytest.mark.parametrize("text", [r'{"scenario": "\ud800"}', r'{"machine": "\udfff", "path": 1}',
                                  r'{"\ud800": 1}', r'{"method": "\ud83d"}'])
def test_lone_surrogates_are_a_422_not_a_500(client, text):
    answer = client.post("/plan", content=text.encode(), headers=JSON)
    assert answer.status_code == 422, answer.text
    assert answer.json()["error"]["field"] == "body"


def test_error_echoes_survive_lone_surrogates():
    from service.errors import error_body

    body = error_body("x", "bad \ud800", field="a.\udfff", value="\ud800" * 3)
    json.dumps(body).encode("utf-8")
    json.dumps(body, ensure_ascii=False).encode("utf-8")


@pytest.mark.parametrize("headers, content, status, field", [
    ({}, b'{"scenario": "paper-digging"}', 415, "Content-Type"),
    ({"content-type": "text/plain"}, b'{"scenario": "paper-digging"}', 415, "Content-Type"),
    ({**JSON, "content-encoding": "gzip"}, b"\x1f\x8b\x08\x00", 415, "Content-Encoding"),
    (JSON, b'{"scenario": "\xff\xfe"}', 422, "body"),
    (JSON, b"[" * 1000 + b"]" * 1000, 422, "body"),
    (JSON, b'{"scenario": "paper-digging",}', 422, "body"),
])
def test_unreadable_bodies_are_a_documented_4xx_naming_the_header_or_body(client, headers,
                                                                          content, status, field):
    answer = client.post("/plan", content=content, headers=headers)
    assert answer.status_code == status, answer.text
    error = answer.json()["error"]
    assert error["field"] == field
    if status == 415:
        assert error["code"] == "unsupported_media_type"
        assert "Content-Type: application/json" in error["message"] \
            or "Content-Encoding" in error["message"]
    else:
        assert "line 1 column" in error["message"]


@pytest.mark.parametrize("url, content, field, key", [
    ("/plan", b'{"scenario": "paper-digging", "method": "quintic", "method": "toppra"}',
     "method", "method"),
    ("/plan", b'{"scenario": "paper-digging", "\\u006dethod": "quintic", "method": "toppra"}',
     "method", "method"),
    ("/plan", b'{"path": {"kind": "joint", "kind": "joint", "waypoints": '
              b'[[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491]]}}', "path.kind", "kind"),
    ("/simulate", b'{"plan": {"scenario": "paper-levelling", "scenario": "paper-digging"}}',
     "plan.scenario", "scenario"),
    ("/kinematics", b'{"joints": {"boom": [0.1], "stick": [-1.2], "bucket": [-1.0], '
                    b'"boom": [0.2]}, "points": false}', "joints.boom", "boom"),
])
@pytest.mark.parametrize("large", [False, True], ids=["small", "large"])
def test_a_key_twice_in_one_object_is_a_422_naming_it(client, url, content, field, key, large):
    """pydantic and orjson keep a repeated key's last value silently; the service refuses it,
    in a body parsed on the event loop or (over LARGE_BODY_BYTES) in a worker process."""
    from service.body import LARGE_BODY_BYTES

    if large:
        content = content[:1] + b" " * LARGE_BODY_BYTES + content[1:]
    answer = client.post(url, content=content, headers=JSON)
    assert answer.status_code == 422, answer.text
    error = answer.json()["error"]
    assert (error["code"], error["field"], error["value"]) == ("invalid_request", field, key)
    assert "appears twice" in error["message"]


def test_the_same_key_in_different_objects_is_accepted(client, monkeypatch):
    from service import body

    parsed = []
    original = body._keep_pairs
    monkeypatch.setattr(body, "_keep_pairs", lambda pairs: parsed.append(1) or original(pairs))
    segments = {"kind": "cartesian", "interpolation": "segments",
                "waypoints": [[3.5, -1.1, -2.44], [2.5, -1.1, -2.44], [1.5, -1.1, -2.44]]}
    joints = {"boom": [0.1], "stick": [-1.2], "bucket": [-1.0]}
    answers = [client.post("/plan", json={"path": segments, "method": "quintic",
                                          "limits": {"max_speed": {"bucket": 0.2},
                                                     "max_acceleration": {"bucket": 0.5}}}),
               client.post("/kinematics", json={"joints": joints}),
               client.post("/kinematics", json={"joints": {k: v * 20_000 for k, v in
                                                           joints.items()}})]
    assert [answer.status_code for answer in answers] == [200, 200, 200]
    assert parsed       # "bucket" twice in the plan: the pairs were looked at


# -- 500s ---------------------------------------------------------------------------------------

ZERO_PATHS = [
    ({"kind": "levelling", "start": [3.0, -1.1], "end": [3.0, -1.1], "bucket_angle": -2.44},
     "path.end"),
    ({"kind": "digging", "start": [3.0, -1.1], "end": [3.0, -1.1], "depth": 0.0,
      "bucket_angle": [-2.44, -2.44]}, "path.end"),
    ({"kind": "cartesian", "interpolation": "segments",
      "waypoints": [[3.0, -1.1, -2.44], [3.0, -1.1, -2.44], [2.5, -1.1, -2.44]]},
     "path.waypoints.1"),
]


@pytest.mark.parametrize("path, field", ZERO_PATHS)
@pytest.mark.parametrize("method", ["quintic", "lspb", "toppra", "min_jerk"])
def test_zero_length_cartesian_paths_are_a_422(client, path, field, method):
    answer = client.post("/plan", json={"path": path, "method": method})
    assert answer.status_code == 422 and answer.json()["error"]["field"] == field


@pytest.mark.parametrize("path, field", ZERO_PATHS)
def test_zero_length_cartesian_paths_are_a_422_in_simulate(client, path, field):
    answer = client.post("/simulate", json={"plan": {"path": path}})
    assert answer.status_code == 422 and answer.json()["error"]["field"] == "plan." + field \
        or answer.json()["error"]["field"] == field


# -- metrics, CORS, ids, headers ------------------------------------------------------------------

def test_metrics_labels_are_route_templates():
    with TestClient(app_with(api_key="k")) as client:
        for i in range(50):
            client.get(f"/random/{i}")
            client.post(f"/plan/{i}x")
            client.request("FROB", "/plan")
        client.get("/machines/nope", headers={"X-API-Key": "k"})
        text = client.get("/metrics", headers={"X-API-Key": "k"}).text
    assert "/random/" not in text and "FROB" not in text
    assert 'endpoint="unmatched"' in text and 'method="other"' in text
    assert 'endpoint="/machines/{machine_id}"' in text


def test_cors_preflight_needs_no_key_and_401s_carry_cors_headers():
    origin = {"Origin": "https://example.org"}
    with TestClient(app_with(api_key="k", cors_origins=("https://example.org",))) as client:
        preflight = client.options("/plan", headers={**origin,
                                                     "Access-Control-Request-Method": "POST",
                                                     "Access-Control-Request-Headers":
                                                         "x-api-key, content-type"})
        assert preflight.status_code == 200
        assert preflight.headers["access-control-allow-origin"] == "https://example.org"
        refused = client.post("/plan", json={"path": JOINT}, headers=origin)
        assert refused.status_code == 401
        assert refused.headers["access-control-allow-origin"] == "https://example.org"


def test_request_ids_are_capped_and_validated(client):
    assert client.get("/healthz", headers={"X-Request-ID": "ok-1.2:3_4"}).headers[
        "x-request-id"] == "ok-1.2:3_4"
    for bad in ("x" * 20_000, "a b", "<script>", "\xe9"):
        made = client.get("/healthz", headers={"X-Request-ID": bad.encode("latin-1")}).headers[
            "x-request-id"]
        assert made != bad and len(made) == 32


def test_head_is_answered_where_get_is(client):
    for url in ("/healthz", "/"):
        answer = client.head(url)
        assert answer.status_code == 200 and answer.content == b""


def test_the_page_carries_security_headers(client):
    headers = client.get("/").headers
    assert "frame-ancestors 'none'" in headers["content-security-policy"]
    assert "default-src 'self'" in headers["content-security-policy"]
    assert headers["x-content-type-options"] == "nosniff"


# -- worker life and load shedding -----------------------------------------------------------------

def test_readiness_reflects_the_workers():
    with TestClient(app_with()) as client:
        wait_ready(client)
        for worker in list(client.app.state.executor.pool._workers):
            worker.process.kill()
        deadline = time.monotonic() + 2.0
        while client.get("/readyz").status_code == 200:
            assert time.monotonic() < deadline, "readiness missed a dead worker"
            time.sleep(0.05)
        wait_ready(client)       # replaced and warmed


def test_a_full_queue_sheds_load_at_once_with_retry_after():
    slow = {"path": {"kind": "joint", "waypoints": random_waypoints(800)}, "method": "lspb",
            "sample_time": 0.1}
    with TestClient(app_with(queue_limit=0, plan_budget_s=3.0)) as client:
        wait_ready(client)
        first = threading.Thread(target=client.post, args=("/plan",), kwargs={"json": slow})
        first.start()
        time.sleep(0.5)                      # the one worker is busy with it
        started = time.perf_counter()
        shed = client.post("/plan", json={"scenario": "paper-digging", "method": "toppra"})
        elapsed = time.perf_counter() - started
        first.join()
    assert shed.status_code == 503 and shed.json()["error"]["code"] == "overloaded"
    assert shed.headers["retry-after"] == "1" and elapsed < 0.5


def test_a_full_gate_sheds_before_the_body_is_read():
    app = app_with()
    admission = app.state.admission
    for _ in range(admission.capacity):
        assert admission.enter()
    assert not admission.enter()
    received = []
    body = json.dumps({"scenario": "paper-digging", "method": "toppra"}).encode()

    async def main():
        with anyio.fail_after(5):
            return await _asgi(app, "POST", "/plan", [("content-type", "application/json")],
                               [body], received=received)

    answer = anyio.run(main)
    assert received == [] and answer["status"] == 503
    assert json.loads(answer["body"])["error"]["code"] == "overloaded"
    assert answer["headers"]["retry-after"] == "1"
    admission.leave()
    unknown = b'{"scenario": "nope"}'       # answered (404) without a worker
    answer = anyio.run(lambda: _asgi(app, "POST", "/plan", [("content-type", "application/json")],
                                     [unknown], received=received))
    assert answer["status"] == 404 and received == [unknown]
    assert admission.inside == admission.capacity - 1     # its place given back


def test_a_body_still_arriving_holds_no_place():
    app = app_with()
    admission = app.state.admission

    async def main():
        async with anyio.create_task_group() as group:
            group.start_soon(lambda: _asgi(app, "POST", "/plan",
                                           [("content-type", "application/json")],
                                           [b'{"scenario"'], complete=False))
            await anyio.sleep(0.3)
            inside = admission.inside
            group.cancel_scope.cancel()
        return inside

    assert anyio.run(main) == 0


def test_the_budget_starts_when_the_request_arrives():
    """A body that takes 0.8 s to arrive, for work that overruns a 1 s budget: answered 503 by
    budget + 0.5 s after the request arrived, not after its body did."""
    app = app_with(plan_budget_s=1.0)
    body = json.dumps({"path": {"kind": "joint", "waypoints": random_waypoints(800)},
                       "method": "lspb", "sample_time": 0.1}).encode()

    async def main():
        with anyio.fail_after(30):
            return await _asgi(app, "POST", "/plan", [("content-type", "application/json")],
                               [body[:100], body[100:]], pause_s=0.8)

    started = time.perf_counter()
    answer = anyio.run(main)
    elapsed = time.perf_counter() - started
    app.state.executor.close()
    assert answer["status"] == 503, answer
    assert json.loads(answer["body"])["error"]["code"] == "budget_exceeded"
    assert 1.0 <= elapsed < 1.0 + 0.5 + 0.25


def test_a_plain_script_can_use_the_app_without_a_lifespan(tmp_path):
    script = tmp_path / "script.py"
    script.write_text(textwrap.dedent("""
        from fastapi.testclient import TestClient
        from service.app import app
        answer = TestClient(app).post("/plan", json={"scenario": "paper-digging",
                                                     "method": "toppra", "sample_time": 0.05})
        print(answer.status_code)
    """))
    # A budget far above the worker's start (its libraries' import takes seconds on a loaded
    # machine): this test is about the app working from a script, not about its speed.
    environment = {**os.environ, "PYTHONPATH": str(ROOT), "BACKHOE_LOG_LEVEL": "warning",
                   "BACKHOE_PLAN_BUDGET_S": "120"}
    done = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=environment,
                          capture_output=True, text=True, timeout=300)
    assert done.stdout.strip().splitlines()[-1] == "200", done.stdout + done.stderr


# -- strict input and settings ------------------------------------------------------------------

@pytest.mark.parametrize("url, body, field", [
    ("/plan", {"path": JOINT, "duration": "2"}, "duration"),
    ("/plan", {"path": JOINT, "duration": True}, "duration"),
    ("/plan", {"path": {**JOINT, "waypoints": [["0", -1.5, -1.0], [0.3, -1.0, -0.3]]}},
     "path.waypoints.0.0"),
    ("/plan", {"path": {**JOINT, "waypoints": [[False, -1.5, -1.0], [0.3, -1.0, -0.3]]}},
     "path.waypoints.0.0"),
    ("/simulate", {"plan": {"scenario": "paper-digging"}, "hold_time": False}, "hold_time"),
    ("/kinematics", {"joints": {"boom": ["0.1"], "stick": [-1.5], "bucket": [-1.0]}},
     "joints.boom.0"),
])
def test_numbers_are_strict(client, url, body, field):
    answer = client.post(url, json=body)
    assert answer.status_code == 422 and answer.json()["error"]["field"] == field, answer.text


def test_points_answers_are_capped(client):
    n = 10_001
    answer = client.post("/kinematics", json={"joints": {"boom": [0.1] * n, "stick": [-1.5] * n,
                                                         "bucket": [-1.0] * n}, "points": True})
    assert answer.status_code == 422 and answer.json()["error"]["field"] == "points"


@pytest.mark.parametrize("variable, value", [("BACKHOE_PLAN_BUDGET_S", "abc"),
                                             ("BACKHOE_PLAN_BUDGET_S", "-1"),
                                             ("BACKHOE_SIMULATION_BUDGET_S", "0"),
                                             ("BACKHOE_CONCURRENCY", "0"),
                                             ("BACKHOE_CONCURRENCY", "-2"),
                                             ("BACKHOE_QUEUE_LIMIT", "-1"),
                                             ("BACKHOE_MAX_BODY_BYTES", "x")])
def test_bad_or_out_of_range_settings_name_the_variable(monkeypatch, variable, value):
    monkeypatch.setenv(variable, value)
    with pytest.raises(ValueError, match=variable):
        Settings.from_environment()


def test_min_jerk_refuses_too_many_waypoints_before_any_other_work(monkeypatch):
    """The waypoint cap is checked before the spline's dense check, which takes seconds on 1,000
    waypoints (5 s seen in a worker on the loaded machine)."""
    from planning.errors import InvalidProblem
    from planning.machine.catalog import MachineCatalog
    from planning.planners import min_jerk, plan
    from planning.planners.problem import JointPath, PlanProblem, RodLimits

    monkeypatch.setattr(min_jerk, "validate_joint_waypoints", lambda *_: pytest.fail("checked"))
    machine = MachineCatalog().get("boreks2201")
    with pytest.raises(InvalidProblem) as refused:
        plan(PlanProblem(machine, JointPath(np.array(random_waypoints(1000))),
                         RodLimits.of(machine)), "min_jerk")
    assert (refused.value.field, refused.value.value, refused.value.limit) == (
        "path.waypoints", 1000, 8)


def test_the_spec_states_the_structural_rules():
    """The committed spec refuses what the validators refuse: no path and no scenario, not
    exactly one of joints/cylinders/tip, a boolean for a number."""
    jsonschema_rs = pytest.importorskip("jsonschema_rs")
    spec = json.loads((ROOT / "openapi" / "openapi.json").read_text())

    def valid(name: str, body: dict) -> bool:
        schema = {"$ref": f"#/components/schemas/{name}", "components": spec["components"]}
        return jsonschema_rs.validator_for(schema).is_valid(body)

    batch = {"boom": [0.1], "stick": [-1.5], "bucket": [-1.0]}
    assert valid("PlanRequest", {"scenario": "paper-digging"})
    assert valid("PlanRequest", {"path": JOINT})
    assert not valid("PlanRequest", {})
    assert not valid("PlanRequest", {"path": None, "scenario": None})
    assert not valid("SimulateRequest", {"plan": {}})
    assert not valid("SimulateRequest", {"plan": {"scenario": "paper-digging"},
                                         "hold_time": False})
    assert valid("KinematicsRequest", {"joints": batch})
    assert valid("KinematicsRequest", {"joints": batch, "tip": None})
    assert not valid("KinematicsRequest", {"points": True})
    assert not valid("KinematicsRequest", {"joints": batch, "cylinders": batch})


VALIDATOR_RULES = [   # (a body the spec allows, the same body breaking one rule the validators hold)
    ({"path": JOINT}, {"path": {"waypoints": JOINT["waypoints"]}}),                  # kind
    ({"path": JOINT, "load": {"soil": {"category": "I"}}},
     {"path": JOINT, "load": {"soil": {"normal_ratio": 0.2}}}),                     # soil
    ({"path": JOINT, "start_velocity": {"boom": 0.01, "stick": 0.0, "bucket": 0.0}},
     {"path": JOINT, "start_velocity": {"boom": 0.01, "stick": 0.0, "bucket": 0.0},
      "start_rod_velocity": {"boom": 0.01, "stick": 0.0, "bucket": 0.0}}),          # two spaces
    ({"path": JOINT, "method": "jerk_limited", "limits": {"max_jerk": 5.0}},
     {"path": JOINT, "method": "lspb", "limits": {"max_jerk": 5.0}}),               # max_jerk
    ({"path": JOINT, "method": "jerk_limited",
      "start_jerk": {"boom": 0.1, "stick": 0.0, "bucket": 0.0}},
     {"path": JOINT, "start_jerk": {"boom": 0.1, "stick": 0.0, "bucket": 0.0}}),   # start_jerk
    # rates a method refuses ("Boundary fields by method")
    ({"path": JOINT, "method": "lspb", "end_velocity": {"boom": 0.0}},
     {"path": JOINT, "method": "lspb", "end_velocity": {"bucket": 0.03}}),
    ({"scenario": "paper-digging", "method": "lspb", "end_rod_velocity": None},
     {"scenario": "paper-digging", "method": "lspb",
      "end_rod_acceleration": {"boom": 0.0, "stick": 0.01, "bucket": 0.0}}),
    ({"path": JOINT, "method": "toppra", "end_velocity": {"boom": 0.01}},
     {"path": JOINT, "method": "toppra", "end_acceleration": {"stick": 0.01}}),
    ({"path": JOINT, "method": "min_jerk", "start_velocity": {"boom": 0.01}},
     {"scenario": "paper-levelling", "method": "min_jerk", "start_velocity": {"boom": 0.01}}),
    ({"scenario": "paper-levelling", "method": "min_jerk", "end_acceleration": {"boom": 0}},
     {"path": {"kind": "levelling", "start": [3.5, -1.1], "end": [1.0, -1.1],
               "bucket_angle": -2.44}, "method": "min_jerk",
      "end_rod_acceleration": {"boom": 0.0, "stick": 0.0, "bucket": -0.02}}),
    # a zero acceleration stated where lspb or toppra starts from or stops at rest (F14)
    ({"path": JOINT, "method": "quintic", "start_acceleration": {"boom": 0.0}},
     {"path": JOINT, "method": "toppra", "start_acceleration": {"boom": 0.0}}),
    ({"path": JOINT, "method": "jerk_limited", "end_rod_acceleration": {"stick": 0.0}},
     {"path": JOINT, "method": "lspb", "end_rod_acceleration": {"stick": 0.0}}),
    ({"path": JOINT, "method": "toppra", "start_acceleration": {"boom": 0.37143, "stick": 0.55709,
                                                               "bucket": 0.74276}},
     {"path": JOINT, "method": "lspb", "start_rod_acceleration": {}}),
    # a soil is a category or a resistance, not both (F15)
    ({"path": JOINT, "load": {"soil": {"specific_cutting_resistance": 1e5}}},
     {"path": JOINT, "load": {"soil": {"category": "II", "specific_cutting_resistance": 1e5}}}),
    ({"method": "min_jerk", "path": {"kind": "joint", "waypoints": random_waypoints(3)}},
     {"method": "min_jerk", "path": {"kind": "joint", "waypoints": random_waypoints(9)}}),
]


@pytest.mark.parametrize("allowed, refused", VALIDATOR_RULES)
def test_the_spec_states_the_rules_the_validators_hold(client, allowed, refused):
    """Each rule schemathesis found only in validators is in the committed spec: the spec
    refuses the body the service refuses 422, and allows its lawful twin (which the service
    plans, or refuses for a semantic reason only)."""
    jsonschema_rs = pytest.importorskip("jsonschema_rs")
    spec = json.loads((ROOT / "openapi" / "openapi.json").read_text())
    schema = {"$ref": "#/components/schemas/PlanRequest", "components": spec["components"]}
    validator = jsonschema_rs.validator_for(schema)
    assert validator.is_valid(allowed) and not validator.is_valid(refused)
    answer = client.post("/plan", json=refused)
    assert answer.status_code == 422, answer.text
    assert answer.json()["error"]["code"] == "invalid_request"
    from benchmarks.hostile import SEMANTIC_REFUSALS, UNSTATED_RULES

    lawful = client.post("/plan", json=allowed)
    assert lawful.status_code == 200 or lawful.json()["error"]["code"] in SEMANTIC_REFUSALS or any(
        rule in lawful.json()["error"]["message"] for rule in UNSTATED_RULES), lawful.text
