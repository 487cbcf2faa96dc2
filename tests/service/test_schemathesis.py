"""Property-based tests from the committed OpenAPI spec: no input makes the service answer 5xx,
and every answer matches its documented schema."""

import time

import pytest

schemathesis = pytest.importorskip("schemathesis")
from hypothesis import HealthCheck, settings  # noqa: E402
from schemathesis.checks import not_a_server_error  # noqa: E402
from schemathesis.specs.openapi.checks import response_schema_conformance  # noqa: E402

from openapi.generate import TARGET  # noqa: E402
from service.app import create_app  # noqa: E402
from service.settings import Settings  # noqa: E402

# /readyz answers 503 by design until the app's start-up has run, which this app skips.
schema = schemathesis.openapi.from_path(str(TARGET)).exclude(path="/readyz")
# Budgets far above any example's work: this test is about answers, not speed, and on a loaded
# machine a worker replaced mid-run takes seconds to start.
schema.app = create_app(Settings.from_environment(plan_budget_s=60, simulation_budget_s=60))


@pytest.fixture(scope="module", autouse=True)
def _stop_workers():
    # No lifespan here: start the workers now, not on the first heavy example, and wait for them.
    schema.app.state.executor.start(None)
    deadline = time.monotonic() + 300
    while not schema.app.state.executor.status()["ready"] and time.monotonic() < deadline:
        time.sleep(0.2)
    yield
    schema.app.state.executor.close()


@schema.parametrize()
@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=list(HealthCheck))
def test_no_server_errors_and_answers_match_the_spec(case):
    # A heavy request may take its budget and the grace past it to answer.
    case.call_and_validate(checks=[not_a_server_error, response_schema_conformance], timeout=120)
