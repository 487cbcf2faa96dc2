"""Request-scoped access to the settings and the machine catalog (overridable in tests)."""

from __future__ import annotations

from fastapi import Request

from planning.machine.catalog import MachineCatalog
from planning.machine.model import Machine
from service.settings import Settings


def get_settings(request: Request) -> Settings:
    return request.app.state.settings


def get_catalog(request: Request) -> MachineCatalog:
    return request.app.state.catalog


def resolve_machine(request: Request, machine_id: str | None) -> Machine:
    """The named machine, or the default one; ``UnknownMachine`` (404) otherwise."""
    settings = get_settings(request)
    return get_catalog(request).get(machine_id or settings.default_machine)
