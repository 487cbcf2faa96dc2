import time

import pytest

from planning.machine.catalog import MachineCatalog


@pytest.fixture(scope="session")
def catalog() -> MachineCatalog:
    return MachineCatalog()


@pytest.fixture(scope="session")
def machine(catalog):
    return catalog.get("boreks2201")


@pytest.fixture(scope="session")
def client():
    from fastapi.testclient import TestClient

    from service.app import create_app

    with TestClient(create_app()) as test_client:
        # The worker processes warm up first (solver builds): a heavy request sent before they
        # are ready waits for them, against its budget.
        deadline = time.monotonic() + 300
        while test_client.get("/readyz").status_code != 200 and time.monotonic() < deadline:
            time.sleep(0.2)
        yield test_client


@pytest.fixture(scope="session")
def ready_client(client):
    """``client`` once its worker processes have warmed up (solvers, the simulator's kernel), so
    that a first heavy plan is not queued behind the warm-up past its budget."""
    deadline = time.monotonic() + 300
    while client.get("/readyz").status_code != 200 and time.monotonic() < deadline:
        time.sleep(0.5)
    return client
