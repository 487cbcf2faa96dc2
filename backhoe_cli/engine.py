"""The planner and the simulator exactly as the service runs them (``application.answers``), in
this process.

The machine catalog and the settings (``BACKHOE_*`` environment variables the answers depend on)
are loaded once.
"""

from __future__ import annotations

from functools import lru_cache

from application.answers import make_plan, make_simulation
from application.schemas.plan import PlanRequest
from application.schemas.simulate import SimulateRequest
from application.settings import ApplicationSettings
from backhoe_cli.errors import CliError
from planning.machine.catalog import MachineCatalog
from planning.machine.model import Machine


@lru_cache(maxsize=1)
def context() -> tuple[MachineCatalog, ApplicationSettings]:
    """The machine catalog and the settings, read once."""
    try:
        settings = ApplicationSettings.from_environment()
    except ValueError as exc:  # a BACKHOE_* variable that does not parse
        raise CliError(str(exc)) from None
    return MachineCatalog(settings.models_dir), settings


def machine(machine_id: str | None = None) -> Machine:
    """A machine model (the default machine when ``machine_id`` is None)."""
    catalog, settings = context()
    return catalog.get(machine_id or settings.default_machine)


def plan(body: PlanRequest) -> dict:
    """The /plan payload (numpy arrays; SI units) for a validated request."""
    catalog, settings = context()
    return make_plan(catalog, settings, body)


def simulate(body: SimulateRequest) -> dict:
    """The /simulate payload (numpy arrays; SI units) for a request."""
    catalog, settings = context()
    return make_simulation(catalog, settings, body)
