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
        yield test_client
