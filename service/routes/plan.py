"""Trajectory planning."""

from __future__ import annotations

from fastapi import APIRouter, Depends, Request

from planning.planners import plan as run_planner
from service.convert import plan_payload, plan_problem, with_scenario
from service.dependencies import get_settings, resolve_machine
from service.responses import NumpyJSONResponse
from service.routes import ERRORS
from service.scenarios import scenarios
from service.schemas.plan import PlanRequest, PlanResponse, Scenario
from service.settings import Settings

router = APIRouter(tags=["planning"])


@router.post("/plan", operation_id="plan_trajectory", response_model=PlanResponse,
             responses=ERRORS, summary="Plan a trajectory within the cylinder limits")
def plan(body: PlanRequest, request: Request,
         settings: Settings = Depends(get_settings)) -> NumpyJSONResponse:
    # A plain `def`: FastAPI runs it in its thread pool, off the event loop.
    body = with_scenario(body)
    machine = resolve_machine(request, body.machine)
    result = run_planner(plan_problem(body, machine, settings), body.method)
    return NumpyJSONResponse(plan_payload(machine, result, body))


@router.get("/scenarios", operation_id="list_scenarios", response_model=list[Scenario],
            summary="Preset /plan requests: the paper's digging and levelling cases")
def list_scenarios() -> list[dict]:
    return [{"name": name, "description": entry["description"], "request": entry["request"]}
            for name, entry in sorted(scenarios().items())]
