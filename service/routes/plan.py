"""Trajectory planning."""

from __future__ import annotations

from fastapi import APIRouter, Depends, Request
from fastapi.responses import Response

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
async def plan(body: PlanRequest, request: Request,
               settings: Settings = Depends(get_settings)) -> NumpyJSONResponse:
    body = with_scenario(body)
    machine = resolve_machine(request, body.machine)
    problem = plan_problem(body, machine, settings)

    def work() -> bytes:
        result = run_planner(problem, body.method)
        return NumpyJSONResponse(plan_payload(machine, result, body)).body

    content = await request.app.state.executor.run("plan", body.method, settings.plan_budget_s,
                                                   work)
    return Response(content, media_type="application/json")


@router.get("/scenarios", operation_id="list_scenarios", response_model=list[Scenario],
            summary="Preset /plan requests: the paper's digging and levelling cases")
def list_scenarios() -> list[dict]:
    return [{"name": name, "description": entry["description"], "request": entry["request"]}
            for name, entry in sorted(scenarios().items())]
