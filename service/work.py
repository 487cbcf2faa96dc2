"""The work behind /plan and /simulate, as functions of validated requests that return JSON bytes.

They run in the web process's threads (fast methods) or in worker processes (optimisers and
simulations, see ``execution.py``); a worker process gets the request as a plain dict and loads
its own machine catalog once.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from planning.machine.catalog import MachineCatalog
from planning.planners import plan as run_planner
from service.convert import plan_payload, plan_problem, with_scenario
from service.responses import NumpyJSONResponse
from service.schemas.plan import PlanRequest
from service.schemas.simulate import SimulateRequest
from service.settings import Settings


def plan_response(catalog: MachineCatalog, settings: Settings, body: PlanRequest) -> bytes:
    """A /plan answer for a request whose scenario is filled in (``with_scenario``): the plan
    made and serialised."""
    machine = catalog.get(body.machine or settings.default_machine)
    result = run_planner(plan_problem(body, machine, settings), body.method)
    return NumpyJSONResponse(plan_payload(machine, result, body)).body


def simulate_response(catalog: MachineCatalog, settings: Settings,
                      body: SimulateRequest) -> bytes:
    """A /simulate answer: the plan made, then run on the dynamic model, serialised."""
    from planning.simulation.closed_loop import simulate
    from service.simulation import controller_of, simulation_payload, soil_of

    plan_request = with_scenario(body.plan)
    machine = catalog.get(body.machine or plan_request.machine or settings.default_machine)
    planned = run_planner(plan_problem(plan_request, machine, settings), plan_request.method)
    result = simulate(machine, planned.joints, controller=controller_of(body.controller),
                      actuator=body.actuator, payload_kg=body.payload, soil=soil_of(body.soil),
                      model_error=body.model_error, plant_step=body.plant_step,
                      hold_time=body.hold_time, time_budget_s=settings.simulation_budget_s)
    return NumpyJSONResponse(simulation_payload(machine, result)).body


@lru_cache(maxsize=None)
def _process_catalog(models_dir: Path) -> MachineCatalog:
    return MachineCatalog(models_dir)


def plan_in_process(settings: Settings, body: dict) -> bytes:
    """``plan_response`` in a worker process, from the request as a dict."""
    return plan_response(_process_catalog(settings.models_dir), settings,
                         PlanRequest.model_validate(body))


def simulate_in_process(settings: Settings, body: dict) -> bytes:
    """``simulate_response`` in a worker process, from the request as a dict."""
    return simulate_response(_process_catalog(settings.models_dir), settings,
                             SimulateRequest.model_validate(body))


def warm_up(settings: Settings) -> bool:
    """Make a fresh worker process ready: import the solver libraries and build the min-jerk
    solvers of the commonest problem structures by planning the presets once (a new structure
    costs 0.2-0.7 s to build; a built one is reused)."""
    import planning.simulation  # noqa: F401
    from service.scenarios import scenarios

    catalog = _process_catalog(settings.models_dir)
    for name in scenarios():
        plan_response(catalog, settings, with_scenario(PlanRequest.model_validate(
            {"scenario": name, "method": "min_jerk", "sample_time": 0.1})))
    joint = {"kind": "joint", "waypoints": [[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491]]}
    plan_response(catalog, settings, PlanRequest.model_validate(
        {"path": joint, "method": "min_jerk", "sample_time": 0.1}))
    return True
