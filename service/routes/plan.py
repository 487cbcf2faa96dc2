"""Trajectory planning."""

from __future__ import annotations

from fastapi import APIRouter, Depends, Request

from planning.planners import plan as run_planner
from service.convert import plan_payload, plan_problem
from service.dependencies import get_settings, resolve_machine
from service.responses import NumpyJSONResponse
from service.routes import ERRORS
from service.schemas.plan import PlanRequest, PlanResponse
from service.settings import Settings

router = APIRouter(tags=["planning"])


@router.post("/plan", operation_id="plan_trajectory", response_model=PlanResponse,
             responses=ERRORS, summary="Plan a trajectory within the cylinder limits")
def plan(body: PlanRequest, request: Request,
         settings: Settings = Depends(get_settings)) -> NumpyJSONResponse:
    # A plain `def`: FastAPI runs it in its thread pool, off the event loop.
    machine = resolve_machine(request, body.machine)
    result = run_planner(plan_problem(body, machine, settings), body.method)
    return NumpyJSONResponse(plan_payload(machine, result, body.sample_time))
