"""Load test on loopback: uvicorn with N workers, C concurrent clients, for S seconds.

    python -m benchmarks.load_test [--workers 2] [--clients 32] [--seconds 60] [--only KIND,...]

Starts the real server on a free 127.0.0.1 port, drives `/plan` with a mix of methods and paths
(and `/simulate` when the service has it) from C concurrent clients until the time is up, probes
`/healthz` every 100 ms meanwhile from a process of its own (``benchmarks.hostile.health_probe``),
then stops the server. Prints per request kind: count,
throughput, p50/p99 latency, errors (any status other than 200) and among them the 503s the
service sheds load with (``overloaded``), and the /healthz latency (p50, p99, max).
Traffic goes to loopback only; the run is bounded in time.
"""

from __future__ import annotations

import argparse
import asyncio
import itertools
import statistics
import time
from collections import defaultdict

import httpx

from benchmarks.hostile import health_probe, server
from benchmarks.timing import percentile


JOINT = {"kind": "joint", "waypoints": [[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491]]}
MIX = {
    "plan quintic joint": ("/plan", {"method": "quintic", "path": JOINT}),
    "plan quintic digging": ("/plan", {"scenario": "paper-digging", "method": "quintic"}),
    "plan lspb levelling": ("/plan", {"scenario": "paper-levelling", "method": "lspb"}),
    "plan toppra digging": ("/plan", {"scenario": "paper-digging", "method": "toppra"}),
}
OPTIONAL = {
    "plan min_jerk digging": ("/plan", {"scenario": "paper-digging", "method": "min_jerk"}),
    "simulate digging": ("/simulate", {"plan": {"scenario": "paper-digging"}}),
}


async def drive(url: str, clients: int, seconds: float, mix: dict) -> dict:
    latencies: dict[str, list[float]] = defaultdict(list)
    errors: dict[str, int] = defaultdict(int)
    shed: dict[str, int] = defaultdict(int)
    deadline = time.monotonic() + seconds
    kinds = itertools.cycle(mix)

    async def client_loop(http: httpx.AsyncClient) -> None:
        while time.monotonic() < deadline:
            kind = next(kinds)
            path, body = mix[kind]
            started = time.perf_counter()
            try:
                response = await http.post(url + path, json=body)
                ok = response.status_code == 200
                if response.status_code == 503 and \
                        response.json()["error"]["code"] == "overloaded":
                    shed[kind] += 1
            except httpx.HTTPError:
                ok = False
            latencies[kind].append(time.perf_counter() - started)
            if not ok:
                errors[kind] += 1

    limits = httpx.Limits(max_connections=clients + 2)
    async with httpx.AsyncClient(timeout=60, limits=limits) as http:
        await asyncio.gather(*(client_loop(http) for _ in range(clients)))
    return {kind: (latencies[kind], errors[kind], shed[kind]) for kind in mix}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--clients", type=int, default=32)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--only", help="comma-separated request kinds (default: all of them)")
    args = parser.parse_args()
    with server("--workers", str(args.workers)) as (url, _process):
        mix = dict(MIX)
        for kind, (path, body) in OPTIONAL.items():
            if httpx.post(url + path, json=body, timeout=60).status_code == 200:
                mix[kind] = (path, body)
        if args.only:
            mix = {kind: mix[kind] for kind in args.only.split(",")}
        with health_probe(url, interval_s=0.1) as health:
            results = asyncio.run(drive(url, args.clients, args.seconds, mix))
    print(f"uvicorn --workers {args.workers}, {args.clients} concurrent clients, "
          f"{args.seconds:.0f} s, loopback")
    print(f"{'request':24s} {'count':>6s} {'req/s':>7s} {'p50 (ms)':>9s} {'p99 (ms)':>9s} "
          f"{'errors':>6s} {'of which shed':>13s}")
    total = 0
    for kind, (latencies, errors, shed) in results.items():
        total += len(latencies)
        print(f"{kind:24s} {len(latencies):6d} {len(latencies) / args.seconds:7.1f} "
              f"{statistics.median(latencies) * 1e3:9.1f} {percentile(latencies, 0.99) * 1e3:9.1f} "
              f"{errors:6d} {shed:13d}")
    print(f"{'all':24s} {total:6d} {total / args.seconds:7.1f}")
    print(f"{'GET /healthz probe':24s} {len(health):6d} {'':7s} "
          f"{statistics.median(health) * 1e3:9.1f} {percentile(health, 0.99) * 1e3:9.1f} "
          f"  max {max(health) * 1e3:.1f} ms")
    met = percentile(health, 0.99) < 0.05 and max(health) < 0.1
    print(f"/healthz goal (p99 < 50 ms, max < 100 ms): {'met' if met else 'NOT met'}")


if __name__ == "__main__":
    main()
