"""The planner and the simulator exactly as the service runs them, in this process.

The machine catalog and the settings (``BACKHOE_*`` environment variables) are loaded once.
"""

from __future__ import annotations

from functools import lru_cache

from backhoe_cli.errors import CliError
from planning.machine.catalog import MachineCatalog
from planning.machine.model import Machine
from service.convert import with_scenario
from service.schemas.plan import PlanRequest
from service.schemas.simulate import SimulateRequest
from service.settings import Settings
from service.work import make_plan, make_simulation


@lru_cache(maxsize=1)
def context() -> tuple[MachineCatalog, Settings]:
    """The machine catalog and the settings, read once."""
    try:
        settings = Settings.from_environment()
    except ValueError as exc:  # a BACKHOE_* variable that does not parse
        raise CliError(str(exc)) from None
    return MachineCatalog(settings.models_dir), settings


def machine(machine_id: str | None = None) -> Machine:
    """A machine model (the default machine when ``machine_id`` is None)."""
    catalog, settings = context()
    return catalog.get(machine_id or settings.default_machine)


def plan(body: PlanRequest) -> dict:
    """The /plan payload (numpy arrays; SI units) for a request, its scenario filled in."""
    catalog, settings = context()
    return make_plan(catalog, settings, with_scenario(body))


def simulate(body: SimulateRequest) -> dict:
    """The /simulate payload (numpy arrays; SI units) for a request."""
    catalog, settings = context()
    return make_simulation(catalog, settings, body)
