"""The work behind /plan and /simulate, as functions of validated requests that return the
answer's bytes (JSON, or CSV when asked).

They run in the web process's threads (fast methods) or in worker processes (optimisers and
simulations, see ``execution.py``); a worker process gets the request as a plain dict and loads
its own machine catalog once.
"""

from __future__ import annotations

import math
from functools import lru_cache
from pathlib import Path

from planning.dynamics.load import Load
from planning.errors import InvalidProblem
from planning.machine.catalog import MachineCatalog
from planning.planners import plan as run_planner
from service import exports
from service.convert import plan_payload, plan_problem, with_scenario
from service.responses import NumpyJSONResponse
from service.schemas.plan import PlanRequest
from service.schemas.simulate import SimulateRequest
from service.settings import Settings


def make_plan(catalog: MachineCatalog, settings: Settings, body: PlanRequest) -> dict:
    """The /plan payload (``PlanResponse`` shape, numpy arrays) for a request whose scenario is
    filled in (``with_scenario``)."""
    machine = catalog.get(body.machine or settings.default_machine)
    result = run_planner(plan_problem(body, machine, settings), body.method)
    return plan_payload(machine, result, body)


def make_simulation(catalog: MachineCatalog, settings: Settings, body: SimulateRequest) -> dict:
    """The /simulate payload (``SimulateResponse`` shape): the plan made, then run on the
    dynamic model."""
    from planning.simulation.closed_loop import simulate
    from service.simulation import controller_of, simulation_payload, soil_of

    plan_request = with_scenario(body.plan)
    machine = catalog.get(body.machine or plan_request.machine or settings.default_machine)
    soil = soil_of(body.soil)
    simulated_load = Load.of(machine, body.payload, soil, field="")
    problem = plan_problem(plan_request, machine, settings, simulated_load)
    planned = run_planner(problem, plan_request.method)
    planned_load = problem.load or simulated_load
    _check_simulation_samples(planned.duration + body.hold_time, body.controller.sample_time,
                              settings.max_samples)
    result = simulate(machine, planned.joints, controller=controller_of(body.controller),
                      actuator=body.actuator, payload_kg=body.payload, soil=soil,
                      model_error=body.model_error, plant_step=body.plant_step,
                      hold_time=body.hold_time, supply=body.supply,
                      planned_payload_kg=planned_load.payload_kg,
                      planned_soil=planned_load.soil,
                      time_budget_s=settings.simulation_budget_s)
    return simulation_payload(machine, result)


def _check_simulation_samples(simulated_s: float, sample_time_s: float, most: int) -> None:
    """Refuse a simulation whose answer would hold more than ``most`` samples (one per
    controller sample over the plan and the hold)."""
    samples = math.ceil(simulated_s / sample_time_s - 1e-9) + 1  # the last hold reaches the end
    if samples > most:
        shortest = simulated_s / (most - 1) * (1 + 1e-9)
        raise InvalidProblem(
            f"the simulation would answer {samples} samples ({simulated_s:.4g} s at "
            f"{sample_time_s:g} s), over the limit of {most}: raise controller.sample_time to at "
            f"least {shortest:.4g} s or shorten the plan or hold_time",
            field="controller.sample_time", value=sample_time_s, limit=shortest)


RENDERERS = {
    ("plan", "csv"): exports.plan_csv,
    ("plan", "joint_trajectory"): exports.plan_joint_trajectory,
    ("simulate", "csv"): exports.simulation_csv,
    ("simulate", "joint_trajectory"): exports.simulation_joint_trajectory,
}


def render(payload: dict, operation: str, format: str, media: str) -> bytes:
    """A payload as the bytes of the answer: CSV for ``media`` ``csv``, else JSON of ``format``
    (``columns`` as is, ``joint_trajectory`` reshaped)."""
    if media == "csv":
        return RENDERERS[operation, "csv"](payload).encode()
    if format != "columns":
        payload = RENDERERS[operation, format](payload)
    return NumpyJSONResponse(payload).body


def plan_response(catalog: MachineCatalog, settings: Settings, body: PlanRequest,
                  media: str = "json") -> bytes:
    """A /plan answer: the plan made and rendered (see ``render``)."""
    return render(make_plan(catalog, settings, body), "plan", body.format, media)


def simulate_response(catalog: MachineCatalog, settings: Settings, body: SimulateRequest,
                      media: str = "json") -> bytes:
    """A /simulate answer: the simulation run and rendered (see ``render``)."""
    return render(make_simulation(catalog, settings, body), "simulate", body.format, media)


@lru_cache(maxsize=None)
def _process_catalog(models_dir: Path) -> MachineCatalog:
    return MachineCatalog(models_dir)


def plan_in_process(settings: Settings, body: dict, media: str, budget_s: float) -> bytes:
    """``plan_response`` in a worker process, from the request as a dict, within what is left of
    the budget (s)."""
    settings = settings.model_copy(update={"plan_budget_s": budget_s})
    return plan_response(_process_catalog(settings.models_dir), settings,
                         PlanRequest.model_validate(body), media)


def simulate_in_process(settings: Settings, body: dict, media: str, budget_s: float) -> bytes:
    """``simulate_response`` in a worker process, from the request as a dict, within what is
    left of the budget (s)."""
    settings = settings.model_copy(update={"simulation_budget_s": budget_s})
    return simulate_response(_process_catalog(settings.models_dir), settings,
                             SimulateRequest.model_validate(body), media)


WARM_UP_BUDGET_S = 600.0
"""s: budget of each warm-up plan and simulation (builds on a loaded machine take seconds)."""


def warm_up(settings: Settings) -> bool:
    """Make a fresh worker process ready: import the solver libraries and build the min-jerk
    solvers of the commonest problem structures by planning the presets once (a new structure
    costs 0.2-0.7 s to build; a built one is reused), and load the simulator's compiled kernel
    by simulating a short move (about 1 s from numba's cache, several without it). The one
    jerk-limited solver is built on its first use (about 1.4 s, not counted in the planner's
    budget): built here it queued the first heavy requests behind the warm-up."""
    import planning.simulation  # noqa: F401
    from service.scenarios import scenarios

    # Not a request: the builds must finish whatever the request budgets are.
    settings = settings.model_copy(update={"plan_budget_s": WARM_UP_BUDGET_S,
                                           "simulation_budget_s": WARM_UP_BUDGET_S})
    catalog = _process_catalog(settings.models_dir)
    for name in scenarios():
        plan_response(catalog, settings, with_scenario(PlanRequest.model_validate(
            {"scenario": name, "method": "min_jerk", "sample_time": 0.1})))
    joint = {"kind": "joint", "waypoints": [[0.0, -1.5708, -1.0472], [0.3491, -1.0472, -0.3491]]}
    plan_response(catalog, settings, PlanRequest.model_validate(
        {"path": joint, "method": "min_jerk", "sample_time": 0.1}))
    # the simulator's compiled kernel: loaded from numba's disk cache (or compiled) on first use
    simulate_response(catalog, settings, SimulateRequest.model_validate(
        {"plan": {"path": joint}}))
    return True
