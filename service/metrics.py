"""Prometheus metrics of this process: requests, latency, planner and solver failures."""

from __future__ import annotations

from prometheus_client import CollectorRegistry, Counter, Histogram, generate_latest

LATENCY_BUCKETS = (0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30)


class Metrics:
    """The service's metrics in a registry of its own (one per app, so tests stay independent)."""

    def __init__(self) -> None:
        self.registry = CollectorRegistry()
        self.requests = Counter("backhoe_requests_total", "HTTP requests",
                                ["method", "endpoint", "status"], registry=self.registry)
        self.latency = Histogram("backhoe_request_seconds", "HTTP request latency, s",
                                 ["method", "endpoint"], buckets=LATENCY_BUCKETS,
                                 registry=self.registry)
        self.failures = Counter("backhoe_planning_failures_total",
                                "Planner, solver and simulation failures by method and error",
                                ["operation", "method", "error"], registry=self.registry)
        self.solves = Histogram("backhoe_operation_seconds", "Planning and simulation time, s",
                                ["operation", "method"], buckets=LATENCY_BUCKETS,
                                registry=self.registry)

    def observe_request(self, method: str, endpoint: str, status: int, seconds: float) -> None:
        self.requests.labels(method, endpoint, str(status)).inc()
        self.latency.labels(method, endpoint).observe(seconds)

    def render(self) -> bytes:
        """The text exposition format."""
        return generate_latest(self.registry)
