"""The work behind /plan and /simulate in a worker process (optimisers and simulations, see
``execution.py``): the application's answers (``application.answers``) for a validated request,
which crosses to the worker as it is (pickled, not validated again), or for a large body, which
crosses as bytes and is validated there (``body.py``); and the worker's warm-up. A worker
process loads its own machine catalog once.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path

from application.answers import plan_response, simulate_response
from application.schemas.plan import PlanRequest
from application.schemas.simulate import SimulateRequest
from planning.errors import BudgetExceeded
from planning.machine.catalog import MachineCatalog
from service.body import validated
from service.responses import MEDIA_TYPES, negotiate
from service.settings import Settings


@lru_cache(maxsize=2)
def process_catalog(models_dir: Path) -> MachineCatalog:
    """The machine catalog of a worker process, loaded once (a process serves one models
    folder; the bound only keeps a test that swaps folders from growing the cache)."""
    return MachineCatalog(models_dir)


@contextmanager
def _the_requests_budget(budget_s: float, left_s: float):
    """A ``BudgetExceeded`` of the work given what was ``left_s`` of the request's ``budget_s``
    (s; one naming ``left_s`` as its limit) names the request's: the limit ``budget_s``, the
    value the seconds spent since the request arrived (the time before the work began counted).
    (A plan inside a simulation has a budget of its own, and keeps its error as it is.)"""
    try:
        yield
    except BudgetExceeded as error:
        if not (isinstance(error.limit, (int, float)) and abs(error.limit - left_s) <= 1e-9):
            raise
        spent = error.value if isinstance(error.value, (int, float)) else left_s
        raise BudgetExceeded(error.message, field=error.field or "budget_s",
                             value=float(spent) + max(budget_s - left_s, 0.0),
                             limit=budget_s) from None


def plan_in_process(settings: Settings, body: PlanRequest, media: str, budget_s: float) -> bytes:
    """``plan_response`` in a worker process, within what is left of the budget (s)."""
    with _the_requests_budget(settings.plan_budget_s, budget_s):
        settings = settings.model_copy(update={"plan_budget_s": budget_s})
        return plan_response(process_catalog(settings.models_dir), settings, body, media)


def simulate_in_process(settings: Settings, body: SimulateRequest, media: str,
                        budget_s: float) -> bytes:
    """``simulate_response`` in a worker process, within what is left of the budget (s)."""
    with _the_requests_budget(settings.simulation_budget_s, budget_s):
        settings = settings.model_copy(update={"simulation_budget_s": budget_s})
        return simulate_response(process_catalog(settings.models_dir), settings, body, media)



def plan_from_bytes(settings: Settings, body: bytes, accept: str | None,
                    budget_s: float) -> tuple[bytes, str]:
    """The /plan answer to a large body, in a worker process (``service/body.py``): validated,
    then what the route does with it, within what is left of the budget (s)."""
    request = validated(PlanRequest, body)
    media = negotiate(accept)
    return plan_in_process(settings, request, media, budget_s), MEDIA_TYPES[media]


def simulate_from_bytes(settings: Settings, body: bytes, accept: str | None,
                        budget_s: float) -> tuple[bytes, str]:
    """The /simulate answer to a large body, in a worker process (``service/body.py``)."""
    request = validated(SimulateRequest, body)
    media = negotiate(accept)
    process_catalog(settings.models_dir).get(request.machine or request.plan.machine
                                             or settings.default_machine)
    return simulate_in_process(settings, request, media, budget_s), MEDIA_TYPES[media]


WARM_UP_BUDGET_S = 600.0
"""s: budget of each warm-up plan and simulation (builds on a loaded machine take seconds)."""


def warm_up_steps(settings: Settings) -> Iterator[str]:
    """The steps that make a fresh worker process fast, each a fraction of a second to a few
    seconds, run by the worker between requests (``worker.warm_between_tasks``): build the
    min-jerk solvers of the commonest problem structures by planning the presets once (a new
    structure costs 0.2-0.7 s to build; a built one is reused), load the simulator's compiled
    kernel by simulating a short move (about 1 s from numba's cache, several without it), and
    build the jerk-limited solvers (about 1.7 s each) by planning the presets. Each yields what it
    did."""
    import planning.simulation  # noqa: F401
    from application.scenarios import scenarios

    # Not a request: the builds must finish whatever the request budgets are.
    settings = settings.model_copy(update={"plan_budget_s": WARM_UP_BUDGET_S,
                                           "simulation_budget_s": WARM_UP_BUDGET_S})
    catalog = process_catalog(settings.models_dir)
    for name in scenarios():
        plan_response(catalog, settings, PlanRequest.model_validate(
            {"scenario": name, "method": "min_jerk", "sample_time": 0.1}))
        yield f"min_jerk {name}"
    joint = {"kind": "joint", "waypoints": [[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491]]}
    plan_response(catalog, settings, PlanRequest.model_validate(
        {"path": joint, "method": "min_jerk", "sample_time": 0.1}))
    yield "min_jerk joint"
    # the simulator's compiled kernel: loaded from numba's disk cache (or compiled) on first use
    simulate_response(catalog, settings, SimulateRequest.model_validate(
        {"plan": {"path": joint}}))
    yield "simulation kernel"
    for name in scenarios():    # the presets' series take different degrees: one solver each
        plan_response(catalog, settings, PlanRequest.model_validate(
            {"scenario": name, "method": "jerk_limited", "sample_time": 0.1}))
        yield f"jerk_limited {name}"
