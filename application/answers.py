"""Requests in, answers out: the plan or the simulation a validated request asks for, as the
payload (numpy arrays, SI units) and as the answer's bytes (JSON, CSV or the ROS shape).

The same functions serve the HTTP service (in its threads or worker processes) and the command
line; nothing here knows about HTTP.
"""

from __future__ import annotations

import math

from application import exports
from application.convert import as_given, plan_payload, plan_problem
from application.encoding import json_bytes
from application.schemas.plan import PlanRequest, PlanResponse
from application.schemas.simulate import SimulateRequest, SimulateResponse
from application.settings import ApplicationSettings
from planning.dynamics.load import Load
from planning.errors import InvalidProblem, PlanningError
from planning.machine.catalog import MachineCatalog
from planning.planners import plan as run_planner


def make_plan(catalog: MachineCatalog, settings: ApplicationSettings, body: PlanRequest) -> dict:
    """The /plan payload (``PlanResponse`` shape, numpy arrays) for a validated request."""
    machine = catalog.get(body.machine or settings.default_machine)
    problem = plan_problem(body, machine, settings)
    try:
        result = run_planner(problem, body.method)
    except PlanningError as error:
        raise as_given(error, body, problem) from None
    return plan_payload(machine, result, body)


def make_simulation(catalog: MachineCatalog, settings: ApplicationSettings,
                    body: SimulateRequest) -> dict:
    """The /simulate payload (``SimulateResponse`` shape): the plan made, then run on the
    dynamic model."""
    from application.simulation import controller_of, simulation_payload, soil_of
    from planning.simulation.closed_loop import simulate

    plan_request = body.plan
    machine = catalog.get(body.machine or plan_request.machine or settings.default_machine)
    soil = soil_of(body.soil)
    simulated_load = Load.of(machine, body.payload, soil, field="")
    problem = plan_problem(plan_request, machine, settings, simulated_load)
    try:
        planned = run_planner(problem, plan_request.method)
    except PlanningError as error:
        raise as_given(error, plan_request, problem) from None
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


def plan_answer(payload: dict) -> PlanResponse:
    """A /plan payload as the typed answer a client reads (``PlanResponse``), from the JSON it
    is sent as."""
    return PlanResponse.model_validate_json(json_bytes(payload))


def simulation_answer(payload: dict) -> SimulateResponse:
    """A /simulate payload as the typed answer a client reads (``SimulateResponse``)."""
    return SimulateResponse.model_validate_json(json_bytes(payload))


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
    return json_bytes(payload)


def plan_response(catalog: MachineCatalog, settings: ApplicationSettings, body: PlanRequest,
                  media: str = "json") -> bytes:
    """A /plan answer: the plan made and rendered (see ``render``)."""
    return render(make_plan(catalog, settings, body), "plan", body.format, media)


def simulate_response(catalog: MachineCatalog, settings: ApplicationSettings,
                      body: SimulateRequest, media: str = "json") -> bytes:
    """A /simulate answer: the simulation run and rendered (see ``render``)."""
    return render(make_simulation(catalog, settings, body), "simulate", body.format, media)
