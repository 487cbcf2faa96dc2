"""Hostile and heavy traffic against the real server on loopback (issue 11).

    python -m benchmarks.hostile [--only fuzz,schemathesis,heavy,memory,bodies,burst]

Starts uvicorn (one web worker, so one worker process) on a free 127.0.0.1 port for each part and
prints a table per part:

- ``fuzz``: 250+ hostile requests (lone surrogates in every string field, wrong types for every
  number, huge arrays, deep nesting, malformed and mis-declared bodies, Content-Length with
  Transfer-Encoding: chunked on raw sockets, random paths and methods, bad request ids). Counts the
  answers by status; a 5xx other than a documented 503 (``budget_exceeded``, ``overloaded``,
  ``worker_lost``) is a failure.
- ``schemathesis``: ``schemathesis run --checks all`` from the committed spec (40 examples per
  operation, /readyz excluded: it is 503 by design while a worker warms up; budgets 60 s).
- ``heavy``: requests that overrun a 2 s plan budget (closed-form plans through 1,000 waypoints,
  new min_jerk structures, simulations of long plans): when each is answered, and when the worker
  process that ran it is gone, against budget + 1 s.
- ``memory``: 100 min_jerk requests cycling through every structure the waypoint cap allows (1 to
  7 segments, with and without the pump-flow limit, line and parabola families), new values each
  time: the worker processes' resident memory after each 20.
- ``bodies``: eight concurrent bodies just under the 2 MB limit (a long unknown list) while
  ``/healthz`` is probed every 20 ms.
- ``burst``: 500 heavy requests at once (toppra digging) while ``/healthz`` is probed: every answer
  within budget + 1 s, the shed ones at once with ``Retry-After``.

Traffic goes to loopback only; every part is bounded in time.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import random
import socket
import statistics
import subprocess
import sys
import time
from collections import Counter
from contextlib import contextmanager
from pathlib import Path

import httpx

from benchmarks.timing import percentile, wait_until_idle
from service.protocol import UVICORN_ARGS

ROOT = Path(__file__).resolve().parents[1]
BUDGET_S = 2.0
DOCUMENTED_503 = {"budget_exceeded", "overloaded", "worker_lost"}
JOINT = {"kind": "joint", "waypoints": [[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491]]}
LIMIT = 2_000_000


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@contextmanager
def server(*uvicorn_args: str, **env: str):
    """uvicorn on a free port with more ``uvicorn_args`` and ``BACKHOE_*`` settings ``env``,
    once ready and idle; yields (url, process)."""
    port = free_port()
    process = subprocess.Popen(
        [sys.executable, "-m", "uvicorn", "service.app:app", "--host", "127.0.0.1", "--port",
         str(port), "--log-level", "warning", "--timeout-keep-alive", "5", *UVICORN_ARGS,
         *uvicorn_args],
        cwd=ROOT,
        env={**os.environ, "BACKHOE_LOG_LEVEL": "warning", **env}, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}"
    try:
        for _ in range(1500):
            try:
                if httpx.get(url + "/readyz", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            time.sleep(0.2)
        # /readyz answers while the workers still warm up and start their spares: timing then
        # would measure that competition for the cores, not the traffic.
        wait_until_idle()
        yield url, process
    finally:
        process.terminate()
        process.wait(timeout=30)


def workers_of(pid: int) -> dict[int, float]:
    """Child processes of ``pid`` -> resident memory, MB."""
    try:
        children = open(f"/proc/{pid}/task/{pid}/children").read().split()
    except OSError:
        return {}
    sizes = {}
    for child in map(int, children):
        try:
            with open(f"/proc/{child}/status") as status:
                rss = next(line for line in status if line.startswith("VmRSS"))
            sizes[child] = int(rss.split()[1]) / 1e3
        except (OSError, StopIteration):
            pass
    return sizes


def wait_ready(url: str, seconds: float = 300) -> None:
    deadline = time.monotonic() + seconds
    while httpx.get(url + "/readyz", timeout=5).status_code != 200:
        if time.monotonic() > deadline:
            raise RuntimeError("the server did not become ready")
        time.sleep(0.2)


# -- fuzz ----------------------------------------------------------------------------------------

SURROGATES = [r"\ud800", r"\udfff", r"\ud83d", r"a\udbffb"]
WRONG_NUMBERS = ['"2"', "true", "false", "null", "[]", "{}", '"NaN"', "1e400"]


def _set(body: dict, dotted: str, raw: str) -> str:
    """``body`` as JSON with the value at ``dotted`` replaced by the raw JSON text ``raw``."""
    marker = "\u0001MARK\u0001"
    target = json.loads(json.dumps(body))
    node, parts = target, dotted.split(".")
    for part in parts[:-1]:
        node = node[int(part)] if isinstance(node, list) else node.setdefault(part, {})
    last = parts[-1]
    if isinstance(node, list):
        node[int(last)] = marker
    else:
        node[last] = marker
    return json.dumps(target).replace(json.dumps(marker), raw)


def fuzz_cases() -> list[tuple[str, str, str, dict, bytes]]:
    """(category, method, path, headers, body) of every hostile request."""
    plan = {"path": JOINT, "method": "quintic"}
    sim = {"plan": {"scenario": "paper-digging"}, "controller": {"kind": "pid"}}
    kin = {"joints": {"boom": [0.1], "stick": [-1.5], "bucket": [-1.0]}}
    json_headers = {"content-type": "application/json"}
    cases = []
    strings = [("/plan", plan, f) for f in ("scenario", "machine", "method", "format",
                                           "path.kind", "path.interpolation")]
    strings += [("/simulate", sim, f) for f in ("machine", "actuator", "controller.kind",
                                               "controller.gains", "plan.scenario")]
    strings += [("/kinematics", kin, "machine")]
    for path, body, field in strings:
        for surrogate in SURROGATES:
            cases.append(("surrogates", "POST", path, json_headers,
                          _set(body, field, f'"{surrogate}"').encode()))
    for path, body in (("/plan", plan), ("/simulate", sim), ("/kinematics", kin)):
        for surrogate in SURROGATES:
            cases.append(("surrogates", "POST", path, json_headers,
                          json.dumps(body)[:-1].encode() + f', "{surrogate}": 1}}'.encode()))
    numbers = [("/plan", plan, f) for f in ("duration", "sample_time", "time_weight",
                                           "start_velocity.boom", "path.waypoints.0.1",
                                           "limits.max_pump_flow", "limits.max_speed.boom")]
    numbers += [("/simulate", sim, f) for f in ("hold_time", "payload", "model_error",
                                               "plant_step", "controller.sample_time",
                                               "controller.boom.kp")]
    numbers += [("/kinematics", kin, "joints.boom.0")]
    for path, body, field in numbers:
        for raw in WRONG_NUMBERS:
            cases.append(("wrong types", "POST", path, json_headers,
                          _set(body, field, raw).encode()))
    waypoints = json.dumps([[0.0, -1.5, -1.0]] * 100_000)
    cases += [
        ("huge arrays", "POST", "/plan", json_headers,
         f'{{"path": {{"kind": "joint", "waypoints": {waypoints}}}}}'.encode()),
        ("huge arrays", "POST", "/plan", json_headers,
         ('{"path": ' + json.dumps(JOINT) + ', "junk": [' + "0," * 600_000 + "0]}").encode()),
        ("huge arrays", "POST", "/kinematics", json_headers,
         json.dumps({"joints": {"boom": [0.1] * 100_001, "stick": [-1.5], "bucket": [-1.0]}})
         .encode()),
        ("huge arrays", "POST", "/kinematics", json_headers,
         json.dumps({"joints": {"boom": [0.1] * 60_000, "stick": [-1.5] * 60_000,
                                "bucket": [-1.0] * 60_000}, "points": True}).encode()),
        ("huge arrays", "POST", "/plan", json_headers,
         json.dumps({"path": {"kind": "cartesian", "waypoints": [[3.0, -1.0, -2.4]] * 50_000}})
         .encode()),
        ("huge arrays", "POST", "/simulate", json_headers,
         json.dumps({"plan": {"path": {"kind": "joint", "waypoints": [[0.0, -1.5, -1.0]]
                                       * 80_000}}}).encode()),
    ]
    for depth in (50, 199, 201, 1000, 10_000, 200_000):
        for path in ("/plan", "/simulate", "/kinematics"):
            nested = "[" * depth + "]" * depth
            cases.append(("deep nesting", "POST", path, json_headers,
                          f'{{"path": {nested}}}'.encode()))
        cases.append(("deep nesting", "POST", "/plan", json_headers,
                      ('{"a":' * depth + "1" + "}" * depth).encode()))
    for text in (b'{"scenario": "paper-digging"', b'{"scenario": "paper-digging",}',
                 b"{'scenario': 'paper-digging'}", b'{"duration": NaN, "path": 1}',
                 b'\xef\xbb\xbf{"scenario": "paper-digging"}', b'{"scenario": "\xff\xfe"}',
                 '{"scenario": "paper-digging"}'.encode("utf-16"), b"", b"null", b"[]", b"123",
                 b'"paper-digging"', b'{"scenario": "paper-digging"} trailing',
                 b'{"scenario": "paper-digging", "scenario": "paper-levelling"}'):
        for path in ("/plan", "/simulate"):
            cases.append(("malformed", "POST", path, json_headers, text))
    body = json.dumps({"scenario": "paper-digging"}).encode()
    for headers in ({}, {"content-type": "text/plain"},
                    {"content-type": "application/x-www-form-urlencoded"},
                    {"content-type": "multipart/form-data; boundary=x"},
                    {"content-type": "application/json", "content-encoding": "gzip"},
                    {"content-type": "application/json", "content-encoding": "br"},
                    {"content-type": "application/json; charset=utf-16"}):
        for path in ("/plan", "/simulate", "/kinematics"):
            cases.append(("content type", "POST", path, headers, body))
    rng = random.Random(11)
    for i in range(20):
        junk = "".join(rng.choice("abc/%._~-{}") for _ in range(rng.randint(1, 60)))
        method = rng.choice(["GET", "POST", "PUT", "DELETE", "PATCH", "FROB", "OPTIONS"])
        cases.append(("paths and methods", method, "/" + junk, {}, b""))
    for header in ("x" * 20_000, "\x01\x02", "a b c", "é" * 10):
        cases.append(("request ids", "GET", "/healthz",
                      {"x-request-id": header.encode("utf-8").decode("latin-1")}, b""))
    return cases


def raw_request(port: int, data: bytes, timeout: float = 30.0,
                half_close: bool = False) -> tuple[int | None, float]:
    """Send ``data`` on a raw socket (then shut down its write side with ``half_close``);
    (status of the answer or None, seconds until it came or the server closed)."""
    started = time.perf_counter()
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as sock:
        try:
            sock.sendall(data)
            if half_close:
                sock.shutdown(socket.SHUT_WR)
        except OSError:
            pass
        try:
            head = sock.recv(65536).split(b"\r\n", 1)[0]
        except OSError:
            head = b""
    status = int(head.split()[1]) if head.startswith(b"HTTP/") else None
    return status, time.perf_counter() - started


def chunked(size: int) -> bytes:
    piece = b'{"path": {"kind": "joint", "waypoints": [' + b"[0.0, -1.5, -1.0]," * (size // 18)
    piece += b"[0.1, -1.5, -1.0]]}}"
    out = []
    for i in range(0, len(piece), 65536):
        part = piece[i:i + 65536]
        out.append(f"{len(part):x}\r\n".encode() + part + b"\r\n")
    return b"".join(out) + b"0\r\n\r\n"


def framing_cases(port: int) -> list[tuple[str, int | None, float]]:
    """Content-Length with Transfer-Encoding: chunked, and other framing tricks, on raw sockets."""
    head = (b"POST /plan HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n")
    results = []
    for size in (3_000_000, 20_000_000):
        data = head + b"Content-Length: 5\r\nTransfer-Encoding: chunked\r\n\r\n" + chunked(size)
        results.append((f"CL 5 + chunked {size // 1_000_000} MB", *raw_request(port, data)))
        data = head + b"Transfer-Encoding: chunked\r\n\r\n" + chunked(size)
        results.append((f"chunked {size // 1_000_000} MB", *raw_request(port, data)))
    data = head + b"Content-Length: 100\r\n\r\n" + b'{"scenario"'
    results.append(("CL 100, 11 bytes sent (slow client)", *raw_request(port, data)))
    data = head + b"Content-Length: 3\r\nContent-Length: 40\r\n\r\n" + b'{"scenario": "paper-digging"}'
    results.append(("two Content-Lengths", *raw_request(port, data)))
    data = head + b"Content-Length: 99999999999\r\n\r\n{}"
    results.append(("CL 1e11", *raw_request(port, data)))
    data = head + b"Content-Length: -5\r\n\r\n{}"
    results.append(("CL -5", *raw_request(port, data)))
    results.append(("head left unfinished", *raw_request(port, head + b"X-Slow: ")))
    results.append(("connected, nothing sent", *raw_request(port, b"")))
    body = b'{"scenario": "paper-digging", "sample_time": 0.05}'
    results.append(("whole request, then half-closed", *raw_request(
        port, head + b"Content-Length: %d\r\n\r\n" % len(body) + body, half_close=True)))
    return results


async def _send(http: httpx.AsyncClient, url: str, case) -> tuple[int, str, int, float]:
    _category, method, path, headers, body = case
    started = time.perf_counter()
    headers = {name: value.encode("latin-1") for name, value in headers.items()}
    response = await http.request(method, url + path, headers=headers, content=body or None)
    code = ""
    if response.status_code >= 500:
        try:
            code = response.json()["error"]["code"]
        except (ValueError, KeyError, TypeError):
            code = "?"
    return response.status_code, code, len(response.content), time.perf_counter() - started


def fuzz() -> bool:
    cases = fuzz_cases()
    with server(BACKHOE_PLAN_BUDGET_S=str(BUDGET_S)) as (url, _process):
        port = int(url.rsplit(":", 1)[1])

        async def run():
            async with httpx.AsyncClient(timeout=120) as http:
                out = []
                for case in cases:          # one at a time: each answer is about its request
                    out.append(await _send(http, url, case))
                return out

        answers = asyncio.run(run())
        framing = framing_cases(port)
        alive = httpx.get(url + "/healthz", timeout=5).status_code == 200
    by_category: dict[str, list] = {}
    for case, answer in zip(cases, answers):
        by_category.setdefault(case[0], []).append(answer)
    print(f"fuzz: {len(cases) + len(framing)} hostile requests, uvicorn, budget {BUDGET_S:g} s")
    print(f"{'category':20s} {'count':>5s}  {'statuses':36s} {'bad 5xx':>7s} {'largest answer':>14s}"
          f" {'slowest (s)':>11s}")
    bad_total = 0
    for category, items in by_category.items():
        statuses = Counter(status for status, *_ in items)
        bad = sum(1 for status, code, *_ in items if status >= 500
                  and not (status == 503 and code in DOCUMENTED_503))
        bad_total += bad
        shown = ", ".join(f"{s}x{n}" for s, n in sorted(statuses.items()))
        print(f"{category:20s} {len(items):5d}  {shown:36s} {bad:7d} "
              f"{max(size for *_, size, _t in items):14d} {max(t for *_, t in items):11.2f}")
    for name, status, seconds in framing:
        bad = status is not None and status >= 500
        bad_total += bad
        print(f"{'framing: ' + name:42s} -> {status}  in {seconds:.2f} s")
    print(f"5xx other than documented 503s: {bad_total}; server alive after: {alive}")
    return bad_total == 0 and alive


# -- heavy ---------------------------------------------------------------------------------------

def random_waypoints(count: int, rng: random.Random) -> list:
    low, high = (-0.3, -2.2, -1.8), (0.6, -1.0, 0.0)
    return [[round(lo + (hi - lo) * rng.random(), 4) for lo, hi in zip(low, high)]
            for _ in range(count)]


def heavy() -> bool:
    rng = random.Random(5)
    cases = [
        ("lspb, 1,000 waypoints", "/plan", {"path": {"kind": "joint", "waypoints":
                                                     random_waypoints(1000, rng)},
                                            "method": "lspb", "sample_time": 0.1}),
        ("quintic, 1,000 waypoints", "/plan", {"path": {"kind": "joint", "waypoints":
                                                        random_waypoints(1000, rng)},
                                               "method": "quintic", "sample_time": 0.1}),
        ("toppra, 1,000 waypoints", "/plan", {"path": {"kind": "joint", "waypoints":
                                                       random_waypoints(1000, rng)},
                                              "method": "toppra", "sample_time": 0.1}),
        ("toppra, 200 tip segments", "/plan", {"path": {"kind": "cartesian",
                                                        "interpolation": "segments",
                                                        "waypoints": [[3.0 + 0.5 * (i % 2), -1.0,
                                                                       -2.4] for i in range(200)]},
                                               "method": "toppra", "sample_time": 0.1}),
    ]
    for count in (8, 7, 6):
        cases.append((f"min_jerk, new structure ({count} waypoints)", "/plan",
                      {"path": {"kind": "joint", "waypoints": random_waypoints(count, rng)},
                       "method": "min_jerk", "limits": {"max_pump_flow": 0.004}}))
    cases.append(("simulate, 200-segment plan", "/simulate",
                  {"plan": {"path": {"kind": "joint", "waypoints": random_waypoints(200, rng)},
                            "sample_time": 0.01}, "controller": {"kind": "pid"}}))
    print(f"heavy: each request alone, plan and simulation budgets {BUDGET_S:g} s, goal "
          f"<= {BUDGET_S + 1:g} s")
    print(f"{'request':40s} {'status':>6s} {'code':>16s} {'answered (s)':>12s} "
          f"{'worker gone (s)':>15s}")
    worst = 0.0
    with server(BACKHOE_PLAN_BUDGET_S=str(BUDGET_S),
                BACKHOE_SIMULATION_BUDGET_S=str(BUDGET_S)) as (url, process):
        for name, path, body in cases:
            wait_ready(url)
            before = set(workers_of(process.pid))
            started = time.perf_counter()
            response = httpx.post(url + path, json=body, timeout=120)
            answered = time.perf_counter() - started
            code = response.json().get("error", {}).get("code", "") if response.status_code != 200 \
                else ""
            gone = None
            while gone is None and time.perf_counter() - started < 30:
                if before - set(workers_of(process.pid)):
                    gone = time.perf_counter() - started
                elif response.status_code != 503:
                    break
                time.sleep(0.01)
            worst = max(worst, answered, gone or 0.0)
            print(f"{name:40s} {response.status_code:6d} {code:>16s} {answered:12.2f} "
                  f"{'-' if gone is None else f'{gone:.2f}':>15s}")
    print(f"slowest answer or worker release: {worst:.2f} s (goal {BUDGET_S + 1:g} s)")
    return worst <= BUDGET_S + 1


# -- memory --------------------------------------------------------------------------------------

def memory() -> bool:
    rng = random.Random(7)
    bodies = []
    for i in range(100):
        flow = {"max_pump_flow": 0.004 + 0.001 * rng.random()} if i % 2 else {}
        kind = i % 9
        if kind < 7:
            path = {"kind": "joint", "waypoints": random_waypoints(kind + 2, rng)}
        elif kind == 7:
            path = {"kind": "levelling", "start": [round(3.0 + rng.random(), 3), -1.1],
                    "end": [round(1.5 + rng.random() * 0.5, 3), -1.1], "bucket_angle": -2.44}
        else:
            path = {"kind": "digging", "start": [round(3.8 + 0.3 * rng.random(), 3), -0.6],
                    "end": [1.6, -0.7], "depth": round(0.3 + 0.2 * rng.random(), 3),
                    "bucket_angle": [-1.92, -3.14]}
        bodies.append({"path": path, "method": "min_jerk", "limits": flow})
    print("memory: 100 min_jerk requests over the 18 structures the caps allow (1-7 segments and "
          "the 2 path families, each with and without a pump-flow limit), new values each time")
    print(f"{'requests':>8s} {'statuses':30s} {'worker RSS (MB)':>16s} {'worker pids':>12s}")
    peak = 0.0
    with server(BACKHOE_PLAN_BUDGET_S="30") as (url, process):
        statuses: Counter = Counter()
        for i, body in enumerate(bodies, 1):
            statuses[httpx.post(url + "/plan", json=body, timeout=120).status_code] += 1
            sizes = workers_of(process.pid)
            peak = max([peak, *sizes.values()])
            if i % 20 == 0:
                shown = ", ".join(f"{s}x{n}" for s, n in sorted(statuses.items()))
                print(f"{i:8d} {shown:30s} {max(sizes.values(), default=0):16.0f} "
                      f"{' '.join(map(str, sizes)):>12s}")
    print(f"peak worker RSS {peak:.0f} MB (bound: the worker is replaced past "
          f"BACKHOE_WORKER_MAX_RSS_MB, 1,500 MB by default)")
    return peak <= 1500 + 500


# -- /healthz under big bodies and bursts -----------------------------------------------------------

GATE_PROBE = json.dumps({"method": "toppra", "path": {"kind": "levelling", "start": [30, 0],
                                                      "end": [31, 0], "bucket_angle": 0}}).encode()
"""A heavy-lane plan refused at once in its worker (the line is out of reach)."""


def probe_loop(url: str, interval_s: float, posts: bool = False) -> None:
    """``python -m benchmarks.hostile --probe URL``: GET /healthz on one keep-alive connection
    every ``interval_s`` until SIGTERM, then print the latencies (s) as JSON. A process of its
    own, as a health checker is: the latencies are the server's, not those of a client busy with
    its own burst. With ``posts`` (``--posts``), also a heavy-lane ``POST /plan`` on a fresh
    connection after each probe (TOPP-RA along a line out of reach): a 503 ``overloaded`` when
    the gate or the lane is full, else a 422 ``unreachable`` from a worker a few ms later;
    printed as [status, s] pairs after the latencies."""
    import http.client
    import signal

    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    print("probing", file=sys.stderr, flush=True)      # (health_probe waits for this line)
    host, port = url.removeprefix("http://").split(":")
    connection, latencies, answers = None, [], []
    while not stop:
        started = time.perf_counter()
        try:
            if connection is None:
                connection = http.client.HTTPConnection(host, int(port), timeout=30)
            connection.request("GET", "/healthz")
            response = connection.getresponse()
            response.read()
            if response.status != 200:
                raise OSError(f"/healthz answered {response.status}")
        except (OSError, http.client.HTTPException):
            connection = None       # counted as it took; the next probe reconnects
        latencies.append(time.perf_counter() - started)
        if posts:
            started = time.perf_counter()
            fresh = http.client.HTTPConnection(host, int(port), timeout=30)
            try:
                fresh.request("POST", "/plan", GATE_PROBE, {"content-type": "application/json"})
                response = fresh.getresponse()
                response.read()
                answers.append((response.status, time.perf_counter() - started))
            except (OSError, http.client.HTTPException):
                answers.append((0, time.perf_counter() - started))
            finally:
                fresh.close()
        time.sleep(interval_s)
    print(json.dumps({"health": latencies, "posts": answers}))


@contextmanager
def health_probe(url: str, interval_s: float = 0.02, posts: list | None = None):
    """Probe ``/healthz`` from another process meanwhile; yields the list the latencies (s) are
    put in when the block ends. ``posts``: also probe the gate (``probe_loop``), its (status,
    s) pairs appended to this list."""
    process = subprocess.Popen([sys.executable, "-m", "benchmarks.hostile", "--probe", url,
                                "--interval", str(interval_s)]
                               + (["--posts"] if posts is not None else []), cwd=ROOT,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    latencies: list[float] = []
    # its imports take seconds on a loaded machine: a SIGTERM before its handler killed it
    # without its latencies
    process.stderr.readline()
    try:
        yield latencies
    finally:
        process.terminate()
        found = json.loads(process.communicate(timeout=60)[0])
        latencies.extend(found["health"])
        if posts is not None:
            posts.extend(tuple(pair) for pair in found["posts"])


async def raw_post(port: int, path: str, body: bytes,
                   headers: str = "Content-Type: application/json\r\n",
                   sent: list | None = None) -> tuple[int, dict, bytes]:
    """POST on a fresh loopback connection with asyncio streams (a client far lighter than
    httpx, so that 500 at once load the server, not the client): (status, headers, body).
    ``sent``: the perf_counter time the request was written is appended to it."""
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    try:
        writer.write(f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1\r\n{headers}Content-Length: "
                     f"{len(body)}\r\nConnection: close\r\n\r\n".encode() + body)
        await writer.drain()
        if sent is not None:
            sent.append(time.perf_counter())
        data = await reader.read()
    finally:
        writer.close()
    head, _, content = data.partition(b"\r\n\r\n")
    lines = head.decode("latin-1").split("\r\n")
    fields = dict(line.split(": ", 1) for line in lines[1:] if ": " in line)
    return int(lines[0].split()[1]), {k.lower(): v for k, v in fields.items()}, content


def _error_code(status: int, content: bytes) -> str:
    if status == 200:
        return "ok"
    try:
        return json.loads(content)["error"]["code"]
    except (ValueError, KeyError, TypeError):
        return "?"


HEALTH_HEADER = (f"{'/healthz during':34s} {'count':>6s} {'p50 (ms)':>9s} {'p99 (ms)':>9s} "
                 f"{'max (ms)':>9s}")


def _health_line(name: str, health: list[float]) -> str:
    return (f"{name:34s} {len(health):6d} {statistics.median(health) * 1e3:9.1f} "
            f"{percentile(health, 0.99) * 1e3:9.1f} {max(health) * 1e3:9.1f}")


def bodies() -> bool:
    filler = ("0," * ((LIMIT - 200) // 2 - 10))[:-1]
    body = ('{"path": ' + json.dumps(JOINT) + ', "junk": [' + filler + "]}").encode()
    assert len(body) < LIMIT
    with server() as (url, _process):
        port = int(url.rsplit(":", 1)[1])

        async def run():
            statuses, sizes, seconds = Counter(), 0, []
            for _round in range(5):
                async def one():
                    started = time.perf_counter()
                    answer = await raw_post(port, "/plan", body)
                    return answer, time.perf_counter() - started

                answers = await asyncio.gather(*(one() for _ in range(8)))
                statuses.update(status for (status, *_), _s in answers)
                sizes = max([sizes, *(len(content) for (*_, content), _s in answers)])
                seconds += [s for _a, s in answers]
            return statuses, sizes, seconds

        with health_probe(url) as health:
            statuses, size, seconds = asyncio.run(run())
    print(f"bodies: 5 rounds of 8 concurrent {len(body) / 1e6:.2f} MB bodies (statuses "
          f"{dict(statuses)}, largest answer {size} bytes, answered in "
          f"{statistics.median(seconds):.2f} s p50, {max(seconds):.2f} s max)")
    print(HEALTH_HEADER)
    print(_health_line("near-limit bodies", health))
    return percentile(health, 0.99) < 0.05 and max(health) < 0.1


def burst(*uvicorn_args: str) -> bool:
    """``uvicorn_args``: more for the server (``--http h11`` to compare parsers)."""
    body = json.dumps({"scenario": "paper-digging", "method": "toppra"}).encode()
    with server(*uvicorn_args, BACKHOE_PLAN_BUDGET_S=str(BUDGET_S)) as (url, _process):
        port = int(url.rsplit(":", 1)[1])

        async def one():
            started, sent = time.perf_counter(), []
            status, headers, content = await raw_post(port, "/plan", body, sent=sent)
            ended = time.perf_counter()
            return (status, _error_code(status, content), headers.get("retry-after"),
                    ended - started, ended - sent[0])

        async def run():
            return await asyncio.gather(*(one() for _ in range(500)))

        gate: list[tuple[int, float]] = []
        with health_probe(url, posts=gate) as health:
            answers = asyncio.run(run())
            time.sleep(0.3)
    print(f"burst: 500 toppra plans at once, budget {BUDGET_S:g} s, queue limit 8, "
          f"load average {os.getloadavg()[0]:.1f}"
          + (f", uvicorn {' '.join(uvicorn_args)}" if uvicorn_args else ""))
    print("(from the client's start of each request, connect included; then from the moment "
          "its request was written)")
    print(f"{'answer':34s} {'count':>6s} {'p50 (s)':>9s} {'max (s)':>9s} {'sent->p50':>9s} "
          f"{'sent->max':>9s} {'Retry-After':>11s}")
    groups: dict[tuple, list] = {}
    for status, code, retry, seconds, after_sent in answers:
        groups.setdefault((status, code, retry), []).append((seconds, after_sent))
    for (status, code, retry), times in sorted(groups.items()):
        total, after = [t for t, _ in times], [a for _, a in times]
        print(f"{f'{status} {code}':34s} {len(times):6d} {statistics.median(total):9.3f} "
              f"{max(total):9.3f} {statistics.median(after):9.3f} {max(after):9.3f} "
              f"{str(retry):>11s}")
    shed_probes = [seconds for status, seconds in gate if status == 503]
    if shed_probes:
        print(f"{'503 to a probe of its own':34s} {len(shed_probes):6d} "
              f"{statistics.median(shed_probes):9.3f} {max(shed_probes):9.3f}   (a POST on a "
              f"fresh connection every 20 ms from the probe's process; connect included)")
    print(HEALTH_HEADER)
    print(_health_line("500-request burst", health))
    slowest = max(seconds for _s, _c, _r, seconds, _a in answers)
    return (slowest <= BUDGET_S + 1 and percentile(health, 0.99) < 0.05
            and max(health) < 0.1)


SEMANTIC_REFUSALS = {
    "unreachable": "a pose, path or stroke outside the workspace, a joint range or a cylinder",
    "infeasible": "no motion within the limits (a duration too short, a force past the relief...)",
    "solver_failed": "the optimiser found no plan within its iterations",
}
"""Error codes with which the service may refuse a body its spec allows: reasons no schema can
state (the README lists them). Any other 422 to a schema-valid body is a rule missing from the
spec, but for those of ``UNSTATED_RULES``."""

UNSTATED_RULES = {
    "lists must have equal lengths": "the x, y, bucket_angle (or boom, stick, bucket) lists of a "
                                     "/kinematics batch: JSON Schema cannot compare lengths",
    "does not lie along the path": "a start or end rate (velocity, acceleration, jerk) that is "
                                   "not a rate along the path's tangent there: geometry",
    "points backwards along the path": "a start or end rate along the path's tangent there but "
                                       "backwards (a velocity, or a start acceleration at rest): "
                                       "a path is followed from its start to its end",
    "must be positive and at most": "a limit override looser than the machine's own (its data "
                                    "file, chosen by `machine`)",
    "the bucket's rated": "a payload over twice the machine's bucket's rated soil mass",
    "has zero length": "a levelling or digging path whose start and end are one point (digging: "
                       "at depth 0) and whose bucket angle does not change: JSON Schema cannot "
                       "compare two fields",
    "every segment must move": "two equal consecutive tip waypoints: JSON Schema cannot compare "
                               "an array's neighbouring items (uniqueItems would also forbid a "
                               "path that comes back to a point)",
}
"""Rules of ``invalid_request`` refusals that JSON Schema cannot state (a phrase of the message
-> why); the README lists them."""


def _register_semantic_check() -> None:
    """When schemathesis imports this module as its hooks (``SCHEMATHESIS_HOOKS``): a check that a
    schema-valid body is refused 422 only for a reason of ``SEMANTIC_REFUSALS``, in place of
    schemathesis's ``positive_data_acceptance`` (which counts every 422)."""
    import schemathesis

    @schemathesis.check
    def refused_only_for_semantic_reasons(ctx, response, case):
        meta = case.meta
        if meta is None or not meta.generation.mode.is_positive or response.status_code != 422:
            return None
        error = response.json().get("error", {})
        unstated = any(rule in str(error.get("message")) for rule in UNSTATED_RULES)
        if error.get("code") not in SEMANTIC_REFUSALS and not unstated:
            raise AssertionError(f"a schema-valid body refused 422 {error.get('code')} on "
                                 f"{error.get('field')}: {error.get('message')}")
        return None


if "schemathesis" in sys.modules and os.environ.get("SCHEMATHESIS_HOOKS") == __name__:
    _register_semantic_check()


def spec_fuzz() -> bool:
    """``schemathesis run --checks all`` from the committed spec against the live server
    (budgets of 60 s: this part is about answers, not speed, and a loaded machine is slow; an
    answer past budget + 1 s fails), with ``positive_data_acceptance`` replaced by
    ``refused_only_for_semantic_reasons``."""
    with server(BACKHOE_PLAN_BUDGET_S="60", BACKHOE_SIMULATION_BUDGET_S="60") as (url, _process):
        done = subprocess.run(
            [str(Path(sys.executable).with_name("schemathesis")), "run",
             str(ROOT / "openapi" / "openapi.json"), "--url", url, "--checks", "all",
             "--exclude-checks", "positive_data_acceptance", "--max-examples", "40",
             "--exclude-path", "/readyz", "--request-timeout", "90",
             "--max-response-time", "61", "--max-time",
             os.environ.get("BACKHOE_SCHEMATHESIS_MAX_TIME", "900"),
             "--suppress-health-check", "all"],
            capture_output=True, text=True, cwd=ROOT,
            env={**os.environ, "SCHEMATHESIS_HOOKS": "benchmarks.hostile"})
    lines = done.stdout.strip().splitlines()
    start = next((i for i, line in enumerate(lines) if "SUMMARY" in line or "FAILURES" in line
                  or "ERRORS" in line), max(0, len(lines) - 40))
    print(f"schemathesis run --checks all on the live server (exit {done.returncode}):")
    print("\n".join(lines[start:]))
    if done.returncode and not lines:
        print(done.stderr[-3000:])
    return done.returncode == 0


PARTS = {"fuzz": fuzz, "schemathesis": spec_fuzz, "heavy": heavy, "memory": memory, "bodies": bodies, "burst": burst}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--only", default=",".join(PARTS))
    parser.add_argument("--probe", metavar="URL", help="probe URL/healthz until SIGTERM (used "
                        "by the parts themselves, in a process of its own)")
    parser.add_argument("--interval", type=float, default=0.02)
    parser.add_argument("--posts", action="store_true", help="with --probe: probe the admission "
                        "gate with a POST too")
    args = parser.parse_args()
    if args.probe:
        probe_loop(args.probe, args.interval, args.posts)
        return
    verdicts = {}
    for name in args.only.split(","):
        verdicts[name] = PARTS[name]()
        print()
    print("goals met: " + ", ".join(f"{name} {'yes' if ok else 'NO'}"
                                    for name, ok in verdicts.items()))


if __name__ == "__main__":
    main()
